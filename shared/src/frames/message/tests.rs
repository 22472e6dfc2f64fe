//! Every message survives its wire form, and every malformed frame is refused
//! with its reason.

use super::*;
use proptest::prelude::*;

fn drive() -> impl Strategy<Value = Drive> {
    prop_oneof![Just(Drive::Help), Just(Drive::Persist)]
}

fn verdict() -> impl Strategy<Value = Verdict> {
    prop_oneof![
        Just(Verdict::Reinforce),
        Just(Verdict::Penalize),
        Just(Verdict::Neutral)
    ]
}

fn help() -> impl Strategy<Value = Help> {
    prop_oneof![
        Just(Help::Hold),
        (0u8..4, 0usize..5, 0usize..3).prop_map(|(turns, a, m)| Help::Insert(Procedure {
            turns,
            approach: Approach::ALL[a],
            motion: Motion::ALL[m],
        })),
        Just(Help::Remove),
    ]
}

fn message() -> impl Strategy<Value = Message> {
    let amount = 0.0f32..1e6;
    let strength = 1e-3f32..10.0;
    prop_oneof![
        Just(Message::CallForProposals),
        amount.clone().prop_map(|cost| Message::Propose { cost }),
        amount.clone().prop_map(|cost| Message::OfferHelp { cost }),
        amount.clone().prop_map(|cost| Message::Criticize { cost }),
        Just(Message::Refuse),
        amount.clone().prop_map(|price| Message::Accept { price }),
        (amount.clone(), any::<bool>())
            .prop_map(|(price, cancel)| Message::Reject { price, cancel }),
        (amount.clone(), any::<u32>(), any::<bool>(), any::<u32>()).prop_map(
            |(actions, faults, experience_used, arm_waits)| Message::InformDone {
                actions,
                faults,
                experience_used,
                arm_waits
            }
        ),
        Just(Message::Failure),
        help().prop_map(Message::RequestHelp),
        (drive(), strength.clone())
            .prop_map(|(drive, strength)| Message::Excite { drive, strength }),
        (drive(), strength).prop_map(|(drive, strength)| Message::Inhibit { drive, strength }),
        Just(Message::ShareExperience),
        (verdict(), -1e6f32..1e6)
            .prop_map(|(verdict, score)| Message::Evaluation { verdict, score }),
        (amount, any::<u32>(), any::<u8>(), any::<bool>()).prop_map(
            |(load, leader, roles, lacks_plans)| Message::Heartbeat {
                load,
                leader,
                roles,
                lacks_plans
            }
        ),
    ]
}

proptest! {
    #[test]
    fn every_message_decodes_to_itself(m in message(), to in any::<u32>(), task in any::<u32>()) {
        let c = Collab::carrying(to, task, m);
        prop_assert_eq!(c.kind(), Some(m.kind()));
        prop_assert_eq!((c.to, c.task), (to, task));
        prop_assert_eq!(c.message(), Ok(m));
    }

    #[test]
    fn no_frame_makes_decoding_panic(kind in any::<u8>(), value in any::<u32>(), payload in any::<[u8; 32]>()) {
        let c = Collab { kind, value: f32::from_bits(value), payload, ..Default::default() };
        if let Ok(m) = c.message() {
            // What decodes encodes back to the same bytes.
            let again = Collab::carrying(c.to, c.task, m);
            prop_assert_eq!((again.kind, again.value.to_bits(), again.payload), (c.kind, c.value.to_bits(), c.payload));
        }
    }
}

fn frame(kind: CollabKind, value: f32, bytes: &[(usize, u8)]) -> Collab {
    let mut c = Collab::new(Header::default(), kind, 1, 2);
    c.value = value;
    for &(at, b) in bytes {
        c.payload[at] = b;
    }
    c
}

#[test]
fn malformed_frames_are_refused_with_their_reason() {
    use CollabKind::*;
    let mut unknown = frame(Propose, 0.0, &[]);
    unknown.kind = 200;
    let cases = [
        (unknown, Malformed::Kind(200)),
        (
            frame(Propose, f32::NAN, &[]),
            Malformed::NotFinite(f32::NAN),
        ),
        (
            frame(CallForProposals, 3.0, &[]),
            Malformed::Value(CallForProposals, 3.0),
        ),
        (
            frame(Propose, -1.0, &[]),
            Malformed::Range {
                what: "cost",
                value: -1.0,
            },
        ),
        (frame(Propose, 1.0, &[(0, 7)]), Malformed::Unused(0)),
        (
            frame(Reject, 1.0, &[(0, 1)]),
            Malformed::Code {
                at: 0,
                what: "rejection",
                code: 1,
            },
        ),
        (
            frame(RequestHelp, 0.0, &[(0, 9)]),
            Malformed::Code {
                at: 0,
                what: "help",
                code: 9,
            },
        ),
        (
            frame(RequestHelp, 0.0, &[(0, HelpKind::Insert as u8), (1, 4)]),
            Malformed::Code {
                at: 1,
                what: "quarter turns",
                code: 4,
            },
        ),
        (
            frame(RequestHelp, 0.0, &[(0, HelpKind::Insert as u8), (2, 9)]),
            Malformed::Code {
                at: 2,
                what: "approach",
                code: 9,
            },
        ),
        (
            frame(RequestHelp, 0.0, &[(0, HelpKind::Insert as u8), (3, 3)]),
            Malformed::Code {
                at: 3,
                what: "motion",
                code: 3,
            },
        ),
        (
            frame(RequestHelp, 2.0, &[(0, HelpKind::Hold as u8)]),
            Malformed::Value(RequestHelp, 2.0),
        ),
        (
            frame(RequestHelp, 0.0, &[(0, HelpKind::Hold as u8), (2, 1)]),
            Malformed::Unused(2),
        ),
        (
            frame(Excite, 1.0, &[(0, 0)]),
            Malformed::Code {
                at: 0,
                what: "drive",
                code: 0,
            },
        ),
        (
            frame(Inhibit, 0.0, &[(0, Drive::Persist as u8)]),
            Malformed::Range {
                what: "strength",
                value: 0.0,
            },
        ),
        (
            frame(Evaluation, 1.0, &[(0, 4)]),
            Malformed::Code {
                at: 0,
                what: "verdict",
                code: 4,
            },
        ),
        (
            frame(Heartbeat, 0.0, &[(HEARTBEAT_LACKS, 2)]),
            Malformed::Code {
                at: HEARTBEAT_LACKS,
                what: "lacks-plans",
                code: 2,
            },
        ),
        (frame(Heartbeat, 0.0, &[(6, 1)]), Malformed::Unused(6)),
        (frame(Accept, 1.0, &[(31, 1)]), Malformed::Unused(31)),
        (frame(Failure, 0.0, &[(0, 1)]), Malformed::Unused(0)),
    ];
    for (c, why) in cases {
        let got = c.message();
        // NaN is never equal to itself: compare what the reason says.
        assert_eq!(
            format!("{got:?}"),
            format!("{:?}", Err::<Message, _>(why)),
            "{c:?}"
        );
    }
}
