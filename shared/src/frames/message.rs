//! What a collaboration frame says, typed. [`Collab`] is the wire form (a kind,
//! a number and 32 payload bytes whose meaning depends on the kind); a
//! [`Message`] is what the agents reason with. [`Collab::message`] decodes and
//! checks a frame (every byte the kind does not use must be zero, every code
//! known, every number finite and in range), [`Collab::carrying`] encodes one.
//! No code outside this file reads or writes the payload bytes.

use super::collab::*;
use super::{Approach, Header, Motion, Procedure};

/// What a `request_help` asks for.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Help {
    /// Hold the part in the fixture while the carrier inserts.
    Hold,
    /// Insert the held part this way (the fixture's advice).
    Insert(Procedure),
    /// Take the part away (it is not the fixture's next).
    Remove,
}

/// A collaboration message: one variant per [`CollabKind`], with what it carries.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Message {
    CallForProposals,
    /// A bid at `cost` (expected actions).
    Propose {
        cost: f32,
    },
    Refuse,
    /// An award at `price`; a holder accepted; advice accepted (price 0).
    Accept {
        price: f32,
    },
    /// A lost bid (the winning `price`); with `cancel`, an earlier accept withdrawn
    /// (an award taken back, a hold called off).
    Reject {
        price: f32,
        cancel: bool,
    },
    /// A task done: a robot's account of it. The feeder's "delivered" and the
    /// fixture's "the part is in" carry zeros.
    InformDone {
        actions: f32,
        faults: u32,
        experience_used: bool,
        /// Moves its arm refused as still busy (a slow arm), over the task.
        arm_waits: u32,
    },
    Failure,
    RequestHelp(Help),
    /// Raise `drive` by `strength` (> 0; 1 = all the way).
    Excite {
        drive: Drive,
        strength: f32,
    },
    /// Lower `drive` by `strength` (> 0; 1 = all the way).
    Inhibit {
        drive: Drive,
        strength: f32,
    },
    ShareExperience,
    /// The arbiter's verdict on the experience a task used, and the receiver's score.
    Evaluation {
        verdict: Verdict,
        score: f32,
    },
    /// Alive: the tasks in hand (`load`), the leader followed, the sender's roles
    /// (bits), and whether it has no plan for its map (for a teacher).
    Heartbeat {
        load: f32,
        leader: u32,
        roles: u8,
        lacks_plans: bool,
    },
    /// A helper offers to hold (`cost`: its way to the fixture).
    OfferHelp {
        cost: f32,
    },
    /// An opponent's cheaper plan for a task it lost, at `cost` (expected
    /// actions, the bids' unit).
    Criticize {
        cost: f32,
    },
}

/// Why a frame does not decode.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
pub enum Malformed {
    /// The kind code is none of [`CollabKind`].
    #[error("unknown kind {0}")]
    Kind(u8),
    /// The number is not finite.
    #[error("its value {0} is not a number")]
    NotFinite(f32),
    /// A kind that carries no number carries one.
    #[error("a {0:?} carries no value, yet has {1}")]
    Value(CollabKind, f32),
    /// A number out of its range (a negative cost, turns outside 1..=3, a strength ≤ 0).
    #[error("{what} {value} is out of range")]
    Range { what: &'static str, value: f32 },
    /// A code byte holds no known code.
    #[error("payload byte {at}: unknown {what} code {code}")]
    Code {
        at: usize,
        what: &'static str,
        code: u8,
    },
    /// A byte the kind does not use is not zero.
    #[error("payload byte {0} is not used by this kind, yet is not zero")]
    Unused(usize),
    /// Flags other than [`CELL_WIDE`](super::CELL_WIDE), or padding not zero.
    #[error("flags {0:#04x} or padding {1:?} hold unknown bits")]
    Flags(u8, [u8; 2]),
}

/// Payload bytes a kind uses (the rest must be zero).
fn used_bytes(kind: CollabKind) -> usize {
    match kind {
        CollabKind::RequestHelp => 4,
        CollabKind::Reject | CollabKind::Excite | CollabKind::Inhibit | CollabKind::Evaluation => 1,
        CollabKind::InformDone => 9,
        CollabKind::Heartbeat => 6,
        _ => 0,
    }
}

fn word(p: &[u8; COLLAB_PAYLOAD]) -> u32 {
    u32::from_le_bytes([p[0], p[1], p[2], p[3]])
}

fn flag(
    p: &[u8; COLLAB_PAYLOAD],
    at: usize,
    set: u8,
    what: &'static str,
) -> Result<bool, Malformed> {
    match p[at] {
        0 => Ok(false),
        c if c == set => Ok(true),
        code => Err(Malformed::Code { at, what, code }),
    }
}

fn at_least_zero(what: &'static str, value: f32) -> Result<f32, Malformed> {
    if value < 0.0 {
        return Err(Malformed::Range { what, value });
    }
    Ok(value)
}

fn strength(value: f32) -> Result<f32, Malformed> {
    if value <= 0.0 {
        return Err(Malformed::Range {
            what: "strength",
            value,
        });
    }
    Ok(value)
}

/// A procedure in payload bytes 1–3 (turns, approach, motion).
fn procedure(p: &[u8; COLLAB_PAYLOAD]) -> Result<Procedure, Malformed> {
    if p[1] > 3 {
        return Err(Malformed::Code {
            at: 1,
            what: "quarter turns",
            code: p[1],
        });
    }
    Ok(Procedure {
        turns: p[1],
        approach: Approach::from_code(p[2]).ok_or(Malformed::Code {
            at: 2,
            what: "approach",
            code: p[2],
        })?,
        motion: Motion::from_code(p[3]).ok_or(Malformed::Code {
            at: 3,
            what: "motion",
            code: p[3],
        })?,
    })
}

fn drive(p: &[u8; COLLAB_PAYLOAD]) -> Result<Drive, Malformed> {
    Drive::from_code(p[0]).ok_or(Malformed::Code {
        at: 0,
        what: "drive",
        code: p[0],
    })
}

impl Message {
    pub fn kind(&self) -> CollabKind {
        match self {
            Message::CallForProposals => CollabKind::CallForProposals,
            Message::Propose { .. } => CollabKind::Propose,
            Message::Refuse => CollabKind::Refuse,
            Message::Accept { .. } => CollabKind::Accept,
            Message::Reject { .. } => CollabKind::Reject,
            Message::InformDone { .. } => CollabKind::InformDone,
            Message::Failure => CollabKind::Failure,
            Message::RequestHelp(_) => CollabKind::RequestHelp,
            Message::Excite { .. } => CollabKind::Excite,
            Message::Inhibit { .. } => CollabKind::Inhibit,
            Message::ShareExperience => CollabKind::ShareExperience,
            Message::Evaluation { .. } => CollabKind::Evaluation,
            Message::Heartbeat { .. } => CollabKind::Heartbeat,
            Message::OfferHelp { .. } => CollabKind::OfferHelp,
            Message::Criticize { .. } => CollabKind::Criticize,
        }
    }

    /// The wire's number and payload of this message.
    fn encode(&self) -> (f32, [u8; COLLAB_PAYLOAD]) {
        let mut p = [0u8; COLLAB_PAYLOAD];
        let value = match *self {
            Message::CallForProposals
            | Message::Refuse
            | Message::Failure
            | Message::ShareExperience => 0.0,
            Message::Propose { cost }
            | Message::OfferHelp { cost }
            | Message::Criticize { cost } => cost,
            Message::Accept { price } => price,
            Message::Reject { price, cancel } => {
                p[0] = if cancel { REJECT_CANCEL } else { 0 };
                price
            }
            Message::InformDone {
                actions,
                faults,
                experience_used,
                arm_waits,
            } => {
                p[..4].copy_from_slice(&faults.to_le_bytes());
                p[4] = experience_used as u8;
                p[5..9].copy_from_slice(&arm_waits.to_le_bytes());
                actions
            }
            Message::RequestHelp(help) => {
                p[0] = match help {
                    Help::Hold => HelpKind::Hold,
                    Help::Remove => HelpKind::Remove,
                    Help::Insert(how) => {
                        p[1] = how.turns;
                        p[2] = how.approach as u8;
                        p[3] = how.motion as u8;
                        HelpKind::Insert
                    }
                } as u8;
                0.0
            }
            Message::Excite { drive, strength } | Message::Inhibit { drive, strength } => {
                p[0] = drive as u8;
                strength
            }
            Message::Evaluation { verdict, score } => {
                p[0] = verdict as u8;
                score
            }
            Message::Heartbeat {
                load,
                leader,
                roles,
                lacks_plans,
            } => {
                p[..4].copy_from_slice(&leader.to_le_bytes());
                p[4] = roles;
                p[HEARTBEAT_LACKS] = lacks_plans as u8;
                load
            }
        };
        (value, p)
    }
}

impl Collab {
    /// A frame to `to` (an agent, or [`BROADCAST`]) about `task` saying `message`;
    /// its header and the sender's position are filled in when it is sent.
    pub fn carrying(to: u32, task: u32, message: Message) -> Self {
        let (value, payload) = message.encode();
        Self {
            header: Header::default(),
            kind: message.kind() as u8,
            to,
            task,
            value,
            payload,
            ..Default::default()
        }
    }

    /// What the frame says, or why it says nothing.
    pub fn message(&self) -> Result<Message, Malformed> {
        let kind = CollabKind::from_code(self.kind).ok_or(Malformed::Kind(self.kind))?;
        let (v, p) = (self.value, &self.payload);
        if !v.is_finite() {
            return Err(Malformed::NotFinite(v));
        }
        if self.flags & !super::CELL_WIDE != 0 || self._pad != [0; 2] {
            return Err(Malformed::Flags(self.flags, self._pad));
        }
        if let Some(at) = (used_bytes(kind)..COLLAB_PAYLOAD).find(|&i| p[i] != 0) {
            return Err(Malformed::Unused(at));
        }
        Ok(match kind {
            CollabKind::CallForProposals
            | CollabKind::Refuse
            | CollabKind::Failure
            | CollabKind::ShareExperience => {
                if v.to_bits() != 0 {
                    return Err(Malformed::Value(kind, v));
                }
                match kind {
                    CollabKind::CallForProposals => Message::CallForProposals,
                    CollabKind::Refuse => Message::Refuse,
                    CollabKind::Failure => Message::Failure,
                    _ => Message::ShareExperience,
                }
            }
            CollabKind::Propose => Message::Propose {
                cost: at_least_zero("cost", v)?,
            },
            CollabKind::OfferHelp => Message::OfferHelp {
                cost: at_least_zero("cost", v)?,
            },
            CollabKind::Criticize => Message::Criticize {
                cost: at_least_zero("cost", v)?,
            },
            CollabKind::Accept => Message::Accept {
                price: at_least_zero("price", v)?,
            },
            CollabKind::Reject => Message::Reject {
                price: at_least_zero("price", v)?,
                cancel: flag(p, 0, REJECT_CANCEL, "rejection")?,
            },
            CollabKind::InformDone => Message::InformDone {
                actions: at_least_zero("actions", v)?,
                faults: word(p),
                experience_used: flag(p, 4, 1, "experience-used")?,
                arm_waits: u32::from_le_bytes([p[5], p[6], p[7], p[8]]),
            },
            CollabKind::RequestHelp => {
                if v.to_bits() != 0 {
                    return Err(Malformed::Value(kind, v));
                }
                let help = match HelpKind::from_code(p[0]) {
                    Some(HelpKind::Hold) => Help::Hold,
                    Some(HelpKind::Remove) => Help::Remove,
                    Some(HelpKind::Insert) => Help::Insert(procedure(p)?),
                    None => {
                        return Err(Malformed::Code {
                            at: 0,
                            what: "help",
                            code: p[0],
                        })
                    }
                };
                if !matches!(help, Help::Insert(_)) {
                    if let Some(at) = (1..4).find(|&i| p[i] != 0) {
                        return Err(Malformed::Unused(at));
                    }
                }
                Message::RequestHelp(help)
            }
            CollabKind::Excite => Message::Excite {
                drive: drive(p)?,
                strength: strength(v)?,
            },
            CollabKind::Inhibit => Message::Inhibit {
                drive: drive(p)?,
                strength: strength(v)?,
            },
            CollabKind::Evaluation => Message::Evaluation {
                verdict: Verdict::from_code(p[0]).ok_or(Malformed::Code {
                    at: 0,
                    what: "verdict",
                    code: p[0],
                })?,
                score: v,
            },
            CollabKind::Heartbeat => Message::Heartbeat {
                load: at_least_zero("load", v)?,
                leader: word(p),
                roles: p[4],
                lacks_plans: flag(p, HEARTBEAT_LACKS, 1, "lacks-plans")?,
            },
        })
    }
}

#[cfg(test)]
mod tests;
