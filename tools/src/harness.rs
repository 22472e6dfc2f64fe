//! A whole cell in one process, without IPC: the sim's own core ([`SimCore`]) and
//! every agent's own runtime loop ([`AgentLoop`]) with its real [`Brain`], wired
//! the way the cell's services wire them in lockstep. Each round every agent gets
//! the collaboration frames and taught plans of the last round, then what the sim
//! emitted (state, map, feedback), in the order its process drains them, and
//! answers; then the sim takes every command. A lockstep run is a pure function
//! of the seed, the cell file and the starting experience, so the harness gives
//! the digest sequence of the multi-process cell (a test holds it to that).

use anyhow::{bail, Result};
use cell_agents::agent_loop::{AgentLoop, Outgoing};
use cell_agents::brain::Brain;
use cell_agents::feeder::Feeder;
use cell_agents::fixture::Fixture;
use cell_agents::robot::brain::RobotBrain;
use cell_shared::clock::ManualClock;
use cell_shared::config::{AgentKind, CellConfig, ClockMode};
use cell_shared::frames::*;
use cell_shared::topics::{Reader, Topic};
use cell_sim::episode::Episode;
use cell_sim::sim_core::{Emit, SimCore};
use std::sync::Arc;
use std::time::Duration;

/// One agent of the harness: its runtime loop and its brain (owned, or borrowed
/// from the caller: `Box::new(&mut brain)`).
pub struct Member<'a> {
    pub id: u32,
    /// Whether the contract lets it read the fixture's sensor.
    senses_fixture: bool,
    agent: AgentLoop,
    pub brain: Box<dyn Brain + 'a>,
}

impl std::fmt::Debug for Member<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Member").field("id", &self.id).finish()
    }
}

/// What a run gave.
#[derive(Debug, Default, Clone)]
pub struct Record {
    /// `(episode, tick, digest)` after every tick, as `run/sim-digests.log` has them.
    pub digests: Vec<(u32, u64, u64)>,
    /// Every finished task's report, in the order sent.
    pub metrics: Vec<TaskMetrics>,
    /// The sim's ground truth of each episode.
    pub truth: Vec<SimTruth>,
    /// The last state.
    pub last_state: Option<SimState>,
    /// Every collaboration frame sent.
    pub collab: u64,
}

/// A cell of real brains around the sim's core, in lockstep.
#[derive(Debug)]
pub struct Harness<'a> {
    core: SimCore,
    members: Vec<Member<'a>>,
    clock: Arc<ManualClock>,
    /// Collaboration frames and taught plans of the last round, for everyone.
    said: Vec<Outgoing>,
    /// The sim's emits not yet delivered.
    emitted: Vec<Emit>,
    pub record: Record,
}

/// What a harness plays.
#[derive(Debug, Clone)]
pub enum Play {
    /// Every episode of the run.
    All,
    /// The planner's episodes of this range.
    Range(std::ops::Range<u32>),
    /// This episode alone (a variant of the caller's making).
    Episode(Box<Episode>),
}

/// The brain the cell file gives agent `id`: a robot from nothing (or the cell's
/// model), kept in memory; the feeder; the fixture.
pub fn brain_for(cell: &CellConfig, id: u32) -> Result<Box<dyn Brain>> {
    let Some(agent) = cell.agent(id) else {
        bail!("the cell file has no agent with id {id}");
    };
    Ok(match agent.kind {
        AgentKind::Robot => Box::new(RobotBrain::open(cell, None, id, None)?),
        AgentKind::Feeder => Box::new(Feeder::new(cell, id)),
        AgentKind::Fixture => Box::new(Fixture::new(cell, id)),
    })
}

impl<'a> Harness<'a> {
    /// The cell with every agent of its file, each from nothing.
    pub fn new(cell: &CellConfig) -> Result<Self> {
        let brains = cell
            .agents
            .iter()
            .map(|a| Ok((a.id, brain_for(cell, a.id)?)))
            .collect::<Result<Vec<_>>>()?;
        Self::with_brains(cell, brains, None)
    }

    /// The cell with these brains (one for every agent of its file), playing the
    /// planner's `episodes` (all of the run's when `None`).
    pub fn with_brains(
        cell: &CellConfig,
        brains: Vec<(u32, Box<dyn Brain + 'a>)>,
        episodes: Option<std::ops::Range<u32>>,
    ) -> Result<Self> {
        Self::playing(cell, brains, episodes.map_or(Play::All, Play::Range))
    }

    /// The cell with these brains, playing what `play` says.
    pub fn playing(
        cell: &CellConfig,
        brains: Vec<(u32, Box<dyn Brain + 'a>)>,
        play: Play,
    ) -> Result<Self> {
        if cell.clock.mode != ClockMode::Lockstep {
            bail!("the harness runs lockstep cells only");
        }
        let clock = Arc::new(ManualClock::default());
        let mut core = SimCore::new(cell.clone(), None, Box::new(clock.clone()));
        core = match play {
            Play::All => core,
            Play::Range(range) => core.playing(range),
            Play::Episode(episode) => core.playing_episode(*episode),
        };
        let mut members: Vec<Member> = brains
            .into_iter()
            .map(|(id, brain)| Member {
                id,
                senses_fixture: cell
                    .agent(id)
                    .is_some_and(|a| Reader::agent(a.kind).may_read(Topic::FixtureSensor)),
                agent: AgentLoop::new(id, true, Box::new(clock.clone())),
                brain,
            })
            .collect();
        members.sort_by_key(|m| m.id);
        let mut h = Self {
            emitted: Vec::new(),
            core,
            members,
            clock,
            said: Vec::new(),
            record: Record::default(),
        };
        h.take_emits();
        // Registration: every agent's first command.
        h.commands_to_sim()?;
        Ok(h)
    }

    pub fn phase(&self) -> SimPhase {
        self.core.phase()
    }

    pub fn core(&self) -> &SimCore {
        &self.core
    }

    /// Hands the sim every command the members left, in id order, and takes what it
    /// emits.
    fn commands_to_sim(&mut self) -> Result<()> {
        let mut said = Vec::new();
        for m in &mut self.members {
            for o in m.agent.take() {
                match o {
                    Outgoing::Cmd(c) => self.core.command(c, m.id as u128),
                    Outgoing::Collab(_) | Outgoing::Teach(..) => {
                        self.record.collab += matches!(o, Outgoing::Collab(_)) as u64;
                        said.push(o);
                    }
                    Outgoing::Metrics(t) => self.record.metrics.push(t),
                    Outgoing::Social(_) | Outgoing::Vision(..) => {}
                }
            }
        }
        self.said = said;
        self.core.commands_taken();
        self.take_emits();
        Ok(())
    }

    /// What the sim emitted: into the record, and to deliver next round.
    fn take_emits(&mut self) {
        for e in self.core.take() {
            match &e {
                Emit::Digest {
                    episode,
                    tick,
                    digest,
                } => self.record.digests.push((*episode, *tick, *digest)),
                Emit::Truth(t) => self.record.truth.push(*t),
                Emit::State(s) => self.record.last_state = Some(*s),
                _ => {}
            }
            self.emitted.push(e);
        }
    }

    /// One round: every member takes what was said and what the sim emitted, and
    /// answers; the sim takes the answers. Returns false when nothing moved (no
    /// emit to deliver: the run is stuck or over).
    pub fn round(&mut self) -> Result<bool> {
        let emitted = std::mem::take(&mut self.emitted);
        if emitted.is_empty() {
            return Ok(false);
        }
        self.clock.advance(Duration::from_millis(1));
        let said = std::mem::take(&mut self.said);
        for m in &mut self.members {
            // The order the agent process drains its inlets in.
            for o in &said {
                match o {
                    Outgoing::Collab(c) => m.agent.collab(*c),
                    Outgoing::Teach(h, p) => m.agent.taught(*h, p.clone()),
                    _ => {}
                }
            }
            for e in &emitted {
                match e {
                    Emit::Sensor(s) if m.senses_fixture => m.agent.sensor(*s, m.brain.as_mut()),
                    _ => {}
                }
            }
            for e in &emitted {
                if let Emit::State(s) = e {
                    m.agent.state(*s);
                }
            }
            for e in &emitted {
                if let Emit::Map(h, cells) = e {
                    m.agent.map(*h, cells);
                }
            }
            for e in &emitted {
                if let Emit::Feedback(f) = e {
                    m.agent.feedback(*f, m.brain.as_mut());
                }
            }
            m.agent.end_batch(m.brain.as_mut())?;
        }
        self.commands_to_sim()?;
        Ok(true)
    }

    /// Runs until every episode is over (or `max_rounds`); errors when the cell
    /// stops moving before.
    pub fn run(&mut self, max_rounds: u64) -> Result<()> {
        self.run_until(max_rounds, |_| false)
    }

    /// Runs until `stop` says so, every episode is over, or `max_rounds`.
    pub fn run_until(
        &mut self,
        max_rounds: u64,
        mut stop: impl FnMut(&Record) -> bool,
    ) -> Result<()> {
        for _ in 0..max_rounds {
            if self.core.phase() == SimPhase::Finished {
                // The members still hear how the last tick went (and report it).
                self.round()?;
                return Ok(());
            }
            if stop(&self.record) {
                return Ok(());
            }
            if !self.round()? {
                bail!(
                    "the cell stopped moving at tick {} ({:?})",
                    self.core.tick(),
                    self.core.phase()
                );
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `cell`, two episodes, run to their end in one process: every task done.
    fn every_task_of_two_episodes(mut cell: CellConfig) -> Harness<'static> {
        cell.scenario.episodes = Some(2);
        let mut h = Harness::new(&cell).expect("harness");
        h.run(100_000).expect("runs");
        let s = h.record.last_state.expect("a state");
        assert_eq!(s.phase(), Some(SimPhase::Finished));
        assert_eq!(s.tasks_done_total, s.tasks_total);
        h
    }

    #[test]
    fn the_default_cell_does_every_task_in_one_process() {
        let h = every_task_of_two_episodes(CellConfig::default_cell());
        let s = h.record.last_state.expect("a state");
        assert_eq!(h.record.metrics.len() as u32, s.tasks_total);
        assert!(h.record.collab > 0, "the organization talked");
    }

    #[test]
    fn the_flat_team_does_every_task_without_a_leader() {
        let mut cell = CellConfig::default_cell();
        cell.social.organization = cell_shared::config::OrganizationForm::Flat;
        let h = every_task_of_two_episodes(cell);
        let robots: std::collections::BTreeSet<u32> =
            h.record.metrics.iter().map(|m| m.header.sender).collect();
        assert!(
            robots.len() > 1,
            "more than one robot took parts: {robots:?}"
        );
    }

    #[test]
    fn a_team_without_a_leader_keeping_its_roles_does_every_task() {
        let mut cell = CellConfig::default_cell();
        cell.social.organization = cell_shared::config::OrganizationForm::Leaderless;
        let h = every_task_of_two_episodes(cell);
        let s = h.record.last_state.expect("a state");
        assert_eq!(h.record.metrics.len() as u32, s.tasks_total);
    }
}
