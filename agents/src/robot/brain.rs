//! The robot's [`Brain`]: it recognizes each new map, learns from feedback,
//! takes its social side's directives, teaches what it learns when it is a
//! teacher and files what it is taught, and answers every tick with one command
//! from its strategy.

use super::recognizer::{self, Recognizer};
use super::society::Society;
use super::strategy::Strategy;
use crate::brain::{Brain, Taught, Turn, VisionOut, MAX_TAUGHT_STEPS};
use crate::learning::experience::{ExperienceStore, Knowledge, Phase, Plan, EXPERIENCE_FILE};
use crate::learning::saver::Saver;
use crate::social::teaching::{self, TaughtPlan};
use anyhow::Result;
use cell_shared::config::{CellConfig, ClockMode, Role};
use cell_shared::frames::*;
use std::collections::HashMap;
use std::path::{Path, PathBuf};
use tracing::{debug, info, warn};

/// The robot's mind: recognition, strategy with learning and experience, its
/// social side; its experience folder, when it has one, keeps what it learns.
/// A clone is a copy of its mind (a harness runs the same robot twice), which
/// keeps what it learns in memory.
#[derive(Debug, Clone)]
pub struct RobotBrain {
    id: u32,
    z_levels: u16,
    strategy: Strategy,
    society: Society,
    teacher: bool,
    heartbeat_every: u64,
    recognizer: Recognizer,
    /// Where experience is saved (none: kept in memory, as the tools' harness does).
    folder: FolderSlot,
    /// Where the gripper is (from the latest feedback or state).
    here: [u16; 2],
    warned_mismatch: bool,
    /// The social state last published, time stamps and motivation aside.
    published: Option<SocialState>,
    /// The class this robot's network gave each taught prototype (presented
    /// once: a teacher sends its prototype with every frame).
    taught_classes: HashMap<Vec<u8>, u32>,
}

/// Least time between two saves off the tick (what a kill loses at most, short
/// of a task's record, which is saved at once).
const SAVE_EVERY: std::time::Duration = std::time::Duration::from_millis(500);

/// The robot's experience folder and the writer that saves into it.
#[derive(Debug)]
struct Folder {
    dir: PathBuf,
    saver: Saver,
}

impl Folder {
    fn new(dir: &Path) -> Self {
        Self {
            dir: dir.to_path_buf(),
            saver: Saver::new("experience-writer", SAVE_EVERY),
        }
    }
}

/// The folder of a robot, if it has one.
#[derive(Debug)]
struct FolderSlot(Option<Folder>);

impl Clone for FolderSlot {
    /// A copy of the mind keeps what it learns in memory: two writers of one
    /// file would overwrite each other.
    fn clone(&self) -> Self {
        Self(None)
    }
}

/// A frame to teach: the class, the way (part and phase; none: the class's
/// knowledge alone), and to whom.
type Wanted = (u32, Option<(u8, Phase)>, u32);

/// Taught prototypes whose class is remembered (more: the memory starts again).
const TAUGHT_CLASSES_KEPT: usize = 256;

impl RobotBrain {
    /// Robot `id` of `cell`: with its experience folder, from what it keeps
    /// there (network and plans); without one, from nothing (or the cell's
    /// model), keeping what it learns in memory.
    pub fn open(
        cell: &CellConfig,
        cell_file: Option<&Path>,
        id: u32,
        agent_dir: Option<&Path>,
    ) -> Result<Self> {
        let agent = cell
            .agent(id)
            .ok_or_else(|| anyhow::anyhow!("the cell file has no agent with id {id}"))?;
        let (recognizer, experience) = match agent_dir {
            Some(dir) => {
                let (experience, note) = ExperienceStore::open(dir);
                if let Some(note) = note {
                    warn!("{note}");
                }
                (Recognizer::open(cell, cell_file, dir)?, experience)
            }
            None => (
                Recognizer::in_memory(cell, cell_file)?,
                ExperienceStore::empty(),
            ),
        };
        info!("experience of {} classes", experience.classes.len());
        let [hx, hy] = cell.home_of(agent);
        let lockstep = cell.clock.mode == ClockMode::Lockstep;
        Ok(Self {
            id,
            z_levels: cell.grid.z_levels,
            strategy: Strategy::new(id, (hx, hy), cell.seed).with_experience(experience),
            society: Society::new(cell, id, 0, lockstep),
            teacher: cell.social.teaching && cell.roles_of(agent).contains(&Role::Teacher),
            heartbeat_every: cell.social.heartbeat_every.max(1) as u64,
            folder: FolderSlot(agent_dir.map(Folder::new)),
            recognizer,
            here: [hx, hy],
            warned_mismatch: false,
            published: None,
            taught_classes: HashMap::new(),
        })
    }

    /// Its random choices start again from `seed` (see [`Strategy::reseed`]).
    pub fn reseed(&mut self, seed: u64) {
        self.strategy.reseed(seed);
    }

    /// What the robot has learnt so far.
    pub fn experience(&self) -> &ExperienceStore {
        self.strategy.experience()
    }

    /// Saves what changed off the tick (when the writer is free; else later).
    fn save_later(&mut self) {
        let Some(f) = &mut self.folder.0 else { return };
        if !self.strategy.dirty() {
            return;
        }
        let experience = self.strategy.experience();
        let path = f.dir.join(EXPERIENCE_FILE);
        if f.saver
            .save_later(&path, || experience.to_json().into_bytes())
        {
            self.strategy.take_dirty();
        }
    }

    /// Saves what changed, on disk before this returns (a task's record: a kill
    /// right after the task must not lose it).
    fn save_now(&mut self) {
        let Some(f) = &mut self.folder.0 else { return };
        if !self.strategy.take_dirty() {
            return;
        }
        let path = f.dir.join(EXPERIENCE_FILE);
        let json = self.strategy.experience().to_json();
        if let Err(e) = f.saver.save_now(&path, json.as_bytes()) {
            warn!(
                robot = self.id,
                "cannot save experience to {}: {e}",
                path.display()
            );
        }
    }

    /// Plans taught by others: the prototype through this robot's own network
    /// gives the class to file the plan under.
    fn learn_taught(&mut self, taught: Vec<Taught>) {
        let mut any = false;
        for (h, payload) in taught {
            if h.header.sender == self.id || (h.to != BROADCAST && h.to != self.id) {
                continue;
            }
            let plan = match teaching::decode(&h, &payload) {
                Ok(p) => p,
                Err(e) => {
                    self.society.stats.dropped[DropReason::Malformed as usize] += 1;
                    warn!(
                        robot = self.id,
                        "dropped a taught plan from {}: {e}", h.header.sender
                    );
                    continue;
                }
            };
            if plan.this_map {
                if self
                    .strategy
                    .found_by_another(&plan.prototype, &plan.knowledge.hidden)
                {
                    self.society.stats.learnt += 1;
                }
                continue;
            }
            let class = match self.taught_classes.get(&plan.prototype) {
                Some(&c) => c,
                None => match self.recognizer.present(&plan.prototype) {
                    Ok((p, _)) => {
                        if self.taught_classes.len() >= TAUGHT_CLASSES_KEPT {
                            self.taught_classes.clear();
                        }
                        self.taught_classes
                            .insert(plan.prototype.clone(), p.class as u32);
                        p.class as u32
                    }
                    Err(e) => {
                        warn!(robot = self.id, "cannot recognize a taught prototype: {e}");
                        continue;
                    }
                },
            };
            let map = (plan.prototype.as_slice(), plan.width, plan.height);
            let knowledge_alone = plan.path.is_empty();
            let known = self
                .strategy
                .experience_mut()
                .adopt_knowledge(class, map, &plan.knowledge);
            let filed = self.strategy.experience_mut().adopt(
                class,
                map,
                plan.part,
                plan.phase,
                Plan {
                    cost: plan.path.len().saturating_sub(1) as u32,
                    path: plan.path,
                    successes: plan.successes.max(1),
                    failures: plan.failures,
                },
            );
            if filed || known {
                any = true;
                self.society.stats.learnt += 1;
                if knowledge_alone {
                    debug!(
                        robot = self.id,
                        "learnt what robot {} knows of class {class}", h.header.sender
                    );
                } else {
                    info!(
                        robot = self.id,
                        "learnt a plan from robot {}: part {} {:?}, filed under class {class}",
                        h.header.sender,
                        plan.part,
                        plan.phase
                    );
                }
            }
        }
        if any {
            self.strategy.taught();
        }
    }

    /// What this robot learnt since the last tick, for everyone; and every plan of
    /// the current class for a peer that said it has none.
    fn teach(&mut self) -> Vec<Taught> {
        let learned = self.strategy.take_learned();
        let known_changed = self.strategy.take_known_changed();
        let hidden_news = self.strategy.take_hidden_news();
        let lacking = self.society.take_lacking();
        if !self.teacher {
            return Vec::new();
        }
        let mut wanted: Vec<Wanted> = learned
            .into_iter()
            .map(|(c, p, ph)| (c, Some((p, ph)), BROADCAST))
            .collect();
        // New procedures, order, holders or hidden voxels ride on a plan of the
        // class when one goes out anyway (with all the class's knowledge, so a
        // frame missed is made good), else go out alone (what is new only).
        let trusted = self.strategy.trusted();
        let class_news = hidden_news.as_ref().filter(|_| trusted);
        let mut alone = None;
        if let Some(class) = self.strategy.class().filter(|c| {
            (known_changed || class_news.is_some()) && !wanted.iter().any(|w| w.0 == *c)
        }) {
            wanted.push((class, None, BROADCAST));
            alone = class_news.cloned();
        }
        let mut out = Vec::new();
        // A map its class's structure does not lay over: what it showed goes
        // out for this map alone.
        if let (Some((width, height, map)), Some(hidden)) =
            (self.strategy.map(), hidden_news.filter(|_| !trusted))
        {
            let plan = TaughtPlan {
                width,
                height,
                prototype: map.to_vec(),
                part: 0,
                phase: Phase::Fetch,
                path: Vec::new(),
                successes: 0,
                failures: 0,
                knowledge: Knowledge {
                    hidden,
                    ..Knowledge::default()
                },
                this_map: true,
            };
            out.push(teaching::encode(&plan, Header::default()));
            self.society.stats.taught += 1;
        }
        if let Some(class) = self.strategy.class() {
            if let Some(c) = self.strategy.experience().class(class) {
                for &peer in &lacking {
                    wanted.extend(
                        c.plans
                            .iter()
                            .map(|((p, ph), _)| (class, Some((*p, *ph)), peer)),
                    );
                }
            }
        }
        for (class, way, to) in wanted {
            let Some(c) = self.strategy.experience().class(class) else {
                continue;
            };
            // Alone, what is new of the hidden structure; with a plan, all of it.
            let knowledge = c.knowledge(alone.as_ref().filter(|_| way.is_none()));
            let (part, phase, path, successes, failures) = match way {
                None => (0, Phase::Fetch, Vec::new(), 0, 0),
                Some((part, phase)) => match c.plan(part, phase) {
                    Some(p) if (2..=MAX_TAUGHT_STEPS).contains(&p.path.len()) => {
                        (part, phase, p.path.clone(), p.successes, p.failures)
                    }
                    _ => continue,
                },
            };
            let plan = TaughtPlan {
                width: c.width,
                height: c.height,
                prototype: c.prototype_cells(),
                part,
                phase,
                path,
                successes,
                failures,
                knowledge,
                this_map: false,
            };
            let (mut h, bytes) = teaching::encode(&plan, Header::default());
            h.to = to;
            out.push((h, bytes));
            self.society.stats.taught += 1;
        }
        out
    }

    /// After the initiation trained the network again: experience, the engines'
    /// values and verdicts still to come follow the classes' prototypes to
    /// their new classes; taught prototypes are recognized again.
    fn refile(&mut self) {
        let recognizer = &self.recognizer;
        let moved = self.strategy.refile(|proto| recognizer.classify(proto));
        self.society.refile(&moved);
        self.society.stats.retrained += 1;
        self.taught_classes.clear();
        info!(
            robot = self.id,
            "recognition trained again: experience of {} classes filed under {:?}",
            moved.len(),
            moved
        );
        self.save_now();
    }

    /// The social state, when it changed (or on a heartbeat tick).
    fn social_update(&mut self, tick: u64) -> Option<SocialState> {
        let s = self.social_state();
        let key = SocialState {
            header: Header::default(),
            help: 0.0,
            persist: 0.0,
            ..s
        };
        if self.published == Some(key) && !tick.is_multiple_of(self.heartbeat_every) {
            return None;
        }
        self.published = Some(key);
        Some(s)
    }

    /// The society's counts, with the class of the map worked on now.
    fn social_state(&self) -> SocialState {
        SocialState {
            class: class_code(self.strategy.class()),
            ..self.society.stats
        }
    }
}

impl Drop for RobotBrain {
    /// What changed since the last write is not left behind on the way out.
    fn drop(&mut self) {
        self.save_now();
    }
}

impl Brain for RobotBrain {
    fn on_map(&mut self, h: &MapHeader, cells: &[u8]) -> Result<Option<VisionOut>> {
        self.save_now();
        let (p, xs) = match self.recognizer.present_seen(cells) {
            Ok((p, xs, retrained)) => {
                if retrained {
                    self.refile();
                }
                (p, xs)
            }
            Err(e) => {
                warn!(robot = self.id, "cannot recognize map {}: {e}", h.map_seq);
                self.strategy.on_map(h, cells, self.z_levels, None);
                return Ok(None);
            }
        };
        info!(
            robot = self.id,
            "map {} (episode {}): class {} T {:.3}{}",
            h.map_seq,
            h.episode,
            p.class,
            p.t,
            if p.new { " (new)" } else { "" }
        );
        self.strategy
            .on_map(h, cells, self.z_levels, Some(p.class as u32));
        let (class, shift) = self.strategy.anchoring();
        if let Some(c) = class.filter(|c| self.strategy.experience().class(*c).is_some()) {
            let of = match c == p.class as u32 {
                true => String::new(),
                false => format!(" (its structure lays over class {}'s map)", p.class),
            };
            info!(
                robot = self.id,
                "experience of class {c} applies{of}; map aligned by {shift:?}"
            );
        }
        Ok(Some(VisionOut {
            header: VisionAgentHeader {
                header: Header::default(),
                map_seq: h.map_seq,
                class: p.class as i32,
                similarity: p.t as f32,
                new_class: p.new as u8,
                _pad: [0; 3],
                width: h.width,
                height: h.height,
            },
            shadow: recognizer::quantize(&xs),
        }))
    }

    fn social(&self) -> Option<SocialState> {
        Some(self.social_state())
    }

    fn on_command_sent(&mut self, seq: u64) {
        self.strategy.command_sent(seq);
    }

    fn on_feedback(&mut self, f: &ActuatorFeedback) {
        self.strategy.on_feedback(f);
        self.here = [f.x, f.y];
        if f.outcome().is_some_and(|o| o.is_fault(f.detail)) {
            self.society
                .on_fault(&self.strategy, self.here, f.header.tick);
        }
    }

    fn after_frames(&mut self) -> Vec<TaskMetrics> {
        let mut out = Vec::new();
        for r in self.strategy.take_reports() {
            let s = &r.stats;
            info!(
                robot = self.id,
                "task done: episode {} part {}: {} actions, {} faults{}",
                r.episode,
                r.part,
                s.actions,
                s.faults,
                if s.experience_used {
                    format!(", plan kept {}/{}", s.plan_kept, s.plan_steps)
                } else {
                    String::new()
                }
            );
            self.society.on_done(&r, self.here, &mut self.strategy);
            out.push(TaskMetrics {
                // Stamped with the tick the part went in on (whenever the
                // batch that holds its feedback ends).
                header: Header {
                    tick: r.tick,
                    ..Header::default()
                },
                episode: r.episode,
                part: r.part,
                experience_used: s.experience_used as u8,
                _pad: [0; 2],
                class: class_code(r.class),
                actions: s.actions,
                faults: s.faults,
                trials: s.trials,
                plan_steps: s.plan_steps,
                plan_kept: s.plan_kept,
            });
        }
        if out.is_empty() {
            self.save_later();
        } else {
            self.save_now();
        }
        out
    }

    fn on_tick(
        &mut self,
        state: &SimState,
        due: Vec<Collab>,
        taught: Vec<Taught>,
        now: u64,
    ) -> Turn {
        self.learn_taught(taught);
        let directives = self.society.on_tick(state, due, now, &mut self.strategy);
        self.strategy.direct(directives);
        if let Some(why) = self.strategy.mismatch(state) {
            if !self.warned_mismatch {
                warn!(robot = self.id, "cannot act: {why}");
                self.warned_mismatch = true;
            }
        }
        let d = self.strategy.decide(state);
        let teach = self.teach();
        self.save_later();
        Turn {
            kind: Some(d.kind),
            d: d.d,
            arg: d.arg,
            collab: std::mem::take(&mut self.society.outbox),
            teach,
            social: self.social_update(state.header.tick),
        }
    }
}
