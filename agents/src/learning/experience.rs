//! The experience store: what worked, kept under the AFS class of the work-space
//! it was learned on, with that work-space's map (the prototype to align a new map
//! with): the ways (plans, per part and phase, with their cost and how often they
//! worked and failed), how each part went in, the order the parts went in, and
//! which needed a holder — the whole procedure of the structure. Versioned JSON
//! in the agent's experience folder; saved atomically; a file that cannot be read
//! (or is of another version) is set aside (renamed, never deleted) and reported.

use crate::robot::belief::Voxel;
use cell_shared::frames::Procedure;
use serde::{Deserialize, Serialize};
use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

/// The store's format version (2: procedures, order and holders beside the ways).
pub const EXPERIENCE_VERSION: u32 = 2;
/// The store's file in the experience folder.
pub const EXPERIENCE_FILE: &str = "experience.json";

/// A phase of a task a plan is for.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Phase {
    /// From where the robot stands to the part.
    Fetch,
    /// From the part to the fixture's insertion point.
    Carry,
}

/// A synthesized plan: the path in the prototype's frame.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Plan {
    pub path: Vec<Voxel>,
    /// Moves along the path.
    pub cost: u32,
    pub successes: u32,
    pub failures: u32,
}

impl Plan {
    pub fn new(path: Vec<Voxel>) -> Self {
        Self {
            cost: path.len().saturating_sub(1) as u32,
            path,
            successes: 1,
            failures: 0,
        }
    }

    /// A use of the plan: a success if most of it survived repair, else a failure.
    fn count_use(&mut self, kept: f64) {
        match kept >= 0.5 {
            true => self.successes += 1,
            false => self.failures += 1,
        }
    }

    /// Successes less failures.
    pub fn standing(&self) -> i64 {
        self.successes as i64 - self.failures as i64
    }
}

/// What the robot knows of one class.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ClassExperience {
    pub width: u16,
    pub height: u16,
    /// The map the first plan of the class was learned on: '0' and '1', row by row.
    pub prototype: String,
    /// Plans by (part, phase).
    pub plans: Vec<((u8, Phase), Plan)>,
    /// How each part went in.
    #[serde(default)]
    pub procedures: BTreeMap<u8, Procedure>,
    /// The parts in the order they went in, as far as seen.
    #[serde(default)]
    pub order: Vec<u8>,
    /// Parts that needed a second robot holding.
    #[serde(default)]
    pub holders: BTreeSet<u8>,
    /// What the top view hides of the structure, found voxel by voxel.
    #[serde(default)]
    pub hidden: Hidden,
}

/// Voxels of a class's structure the top view cannot tell, in the prototype's
/// frame: those found solid, and those found free over a cell the top view shows
/// taken (an opening under a partition's line, a pocket under a roof). What a
/// robot met itself wins over what it was taught.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct Hidden {
    pub solid: BTreeSet<Voxel>,
    pub free: BTreeSet<Voxel>,
}

impl Hidden {
    /// `v` was found solid (`true`) or free. Returns whether that is news.
    pub fn found(&mut self, v: Voxel, solid: bool) -> bool {
        let (into, out) = match solid {
            true => (&mut self.solid, &mut self.free),
            false => (&mut self.free, &mut self.solid),
        };
        out.remove(&v);
        into.insert(v)
    }

    /// What another agent found, where this one found nothing of its own.
    /// Returns whether anything was added.
    pub fn adopt(&mut self, taught: &Hidden) -> bool {
        let mut any = false;
        for &v in &taught.solid {
            any |= !self.free.contains(&v) && self.solid.insert(v);
        }
        for &v in &taught.free {
            any |= !self.solid.contains(&v) && self.free.insert(v);
        }
        any
    }
}

impl ClassExperience {
    pub fn prototype_cells(&self) -> Vec<u8> {
        self.prototype
            .bytes()
            .map(|b| u8::from(b == b'1'))
            .collect()
    }

    pub fn plan(&self, part: u8, phase: Phase) -> Option<&Plan> {
        self.plans
            .iter()
            .find(|(k, _)| *k == (part, phase))
            .map(|(_, p)| p)
    }
}

/// What a class's experience holds beside its ways, for teaching.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct Knowledge {
    pub procedures: BTreeMap<u8, Procedure>,
    pub order: Vec<u8>,
    pub holders: BTreeSet<u8>,
    pub hidden: Hidden,
}

impl ClassExperience {
    /// Procedures, order and holders, with `hidden` (or, `None`, every voxel
    /// the class's structure is known by).
    pub fn knowledge(&self, hidden: Option<&Hidden>) -> Knowledge {
        Knowledge {
            procedures: self.procedures.clone(),
            order: self.order.clone(),
            holders: self.holders.clone(),
            hidden: hidden.unwrap_or(&self.hidden).clone(),
        }
    }

    /// Where `part` comes in the order learnt (unknown: after the known ones).
    pub fn rank(&self, part: u8) -> usize {
        self.order
            .iter()
            .position(|&p| p == part)
            .unwrap_or(self.order.len() + part as usize)
    }
}

/// How a phase went, for the store.
#[derive(Debug, Clone, PartialEq)]
pub struct PhaseResult {
    /// The path taken, loops removed, in the prototype's frame.
    pub path: Vec<Voxel>,
    /// Whether a stored plan was followed.
    pub used_plan: bool,
    /// Share of the plan's steps that survived repair (0..=1).
    pub kept: f64,
    /// The phase went the whole way: its part was taken where it first lay (its
    /// slot), not where a robot put it down. Only a whole way is filed as a plan:
    /// a piece of one (a part fetched again a cell away, a carry taken over
    /// half-way) would pass for a short plan and replace the way itself.
    pub whole: bool,
}

/// Plans that worked, by class.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct ExperienceStore {
    pub version: u32,
    pub classes: BTreeMap<u32, ClassExperience>,
}

/// A name beside `file` in `dir` for setting a file aside that replaces nothing.
pub fn set_aside_name(dir: &Path, file: &str) -> PathBuf {
    let secs = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_secs());
    let mut n = 0;
    loop {
        let p = dir.join(format!(
            "{file}.unreadable-{secs}-{}-{n}",
            std::process::id()
        ));
        if !p.exists() {
            return p;
        }
        n += 1;
    }
}

/// Why the store could not be written.
#[derive(Debug, thiserror::Error)]
#[error("experience store {path}: {cause}")]
pub struct StoreError {
    pub path: PathBuf,
    pub cause: std::io::Error,
}

impl ExperienceStore {
    pub fn empty() -> Self {
        Self {
            version: EXPERIENCE_VERSION,
            classes: BTreeMap::new(),
        }
    }

    pub fn class(&self, class: u32) -> Option<&ClassExperience> {
        self.classes.get(&class)
    }

    /// Files what a phase taught: a first plan is stored; a followed plan gains a
    /// success if most of it survived, a failure if not; a shorter path replaces a
    /// longer one; a plan that keeps failing (standing below −1) gives way to the
    /// path that worked now. Returns whether a plan was stored or changed (worth
    /// teaching).
    pub fn record(
        &mut self,
        class: u32,
        map: (&[u8], u16, u16),
        part: u8,
        phase: Phase,
        result: PhaseResult,
    ) -> bool {
        if result.path.len() < 2 {
            return false;
        }
        let entry = self.class_entry(class, map);
        let stored = entry.plans.iter_mut().find(|(k, _)| *k == (part, phase));
        if !result.whole {
            if let (Some((_, plan)), true) = (stored, result.used_plan) {
                plan.count_use(result.kept);
            }
            return false;
        }
        match stored {
            None => {
                entry.plans.push(((part, phase), Plan::new(result.path)));
                true
            }
            Some((_, plan)) => {
                if result.used_plan {
                    plan.count_use(result.kept);
                }
                let cost = result.path.len().saturating_sub(1) as u32;
                if plan.standing() < -1 {
                    *plan = Plan::new(result.path);
                    true
                } else if cost < plan.cost {
                    plan.path = result.path;
                    plan.cost = cost;
                    true
                } else {
                    false
                }
            }
        }
    }

    /// The experience of `class`, begun with `map` (cells, width, height) as its
    /// prototype when there is none yet.
    fn class_entry(&mut self, class: u32, map: (&[u8], u16, u16)) -> &mut ClassExperience {
        self.classes
            .entry(class)
            .or_insert_with(|| ClassExperience {
                width: map.1,
                height: map.2,
                prototype: map
                    .0
                    .iter()
                    .map(|&c| if c != 0 { '1' } else { '0' })
                    .collect(),
                plans: Vec::new(),
                procedures: BTreeMap::new(),
                order: Vec::new(),
                holders: BTreeSet::new(),
                hidden: Hidden::default(),
            })
    }

    /// Voxel `v` (in the prototype's frame) of a map of `class` was found solid
    /// (`true`) or free. Returns whether that is news.
    pub fn learn_hidden(
        &mut self,
        class: u32,
        map: (&[u8], u16, u16),
        v: Voxel,
        solid: bool,
    ) -> bool {
        self.class_entry(class, map).hidden.found(v, solid)
    }

    /// `part` went in by `p` on a map of `class`. Returns whether that is news.
    pub fn learn_procedure(
        &mut self,
        class: u32,
        map: (&[u8], u16, u16),
        part: u8,
        p: Procedure,
    ) -> bool {
        self.class_entry(class, map).procedures.insert(part, p) != Some(p)
    }

    /// The parts went in in `order` (as far as seen) on a map of `class`: kept
    /// when it says more than what is known, or otherwise (the class is not what
    /// it was). Returns whether that is news.
    pub fn learn_order(&mut self, class: u32, map: (&[u8], u16, u16), order: &[u8]) -> bool {
        let known = &mut self.class_entry(class, map).order;
        let agrees = known.iter().zip(order).all(|(a, b)| a == b);
        if order.len() > known.len() || !agrees {
            *known = order.to_vec();
            return true;
        }
        false
    }

    /// `part` needed a holder on a map of `class`. Returns whether that is news.
    pub fn learn_holder(&mut self, class: u32, map: (&[u8], u16, u16), part: u8) -> bool {
        self.class_entry(class, map).holders.insert(part)
    }

    /// What another agent taught of `class` (procedures, order, holders), where
    /// this agent knows nothing of its own. Returns whether anything was filed.
    pub fn adopt_knowledge(
        &mut self,
        class: u32,
        map: (&[u8], u16, u16),
        knowledge: &Knowledge,
    ) -> bool {
        let entry = self.class_entry(class, map);
        if (entry.width, entry.height) != (map.1, map.2) {
            return false;
        }
        let mut any = false;
        for (&part, &p) in &knowledge.procedures {
            if let std::collections::btree_map::Entry::Vacant(e) = entry.procedures.entry(part) {
                e.insert(p);
                any = true;
            }
        }
        if entry.order.len() < knowledge.order.len() {
            entry.order = knowledge.order.clone();
            any = true;
        }
        for &h in &knowledge.holders {
            any |= entry.holders.insert(h);
        }
        any |= entry.hidden.adopt(&knowledge.hidden);
        any
    }

    /// A plan taught by another agent, for `class` of this agent's network: filed
    /// when the class has no plan for that part and phase (what the robot learnt
    /// itself comes first). Returns whether it was filed.
    pub fn adopt(
        &mut self,
        class: u32,
        map: (&[u8], u16, u16),
        part: u8,
        phase: Phase,
        plan: Plan,
    ) -> bool {
        if plan.path.len() < 2 {
            return false;
        }
        let entry = self.class_entry(class, map);
        if (entry.width, entry.height) != (map.1, map.2) || entry.plan(part, phase).is_some() {
            return false;
        }
        entry.plans.push(((part, phase), plan));
        true
    }

    /// The arbitration's verdict on the plans of `part` in `class`: a success or a
    /// failure more (a plan whose standing falls below −1 gives way next time).
    pub fn judge(&mut self, class: u32, part: u8, good: bool) -> bool {
        let Some(c) = self.classes.get_mut(&class) else {
            return false;
        };
        let mut any = false;
        for (_, plan) in c.plans.iter_mut().filter(|((p, _), _)| *p == part) {
            if good {
                plan.successes += 1;
            } else {
                plan.failures += 1;
            }
            any = true;
        }
        any
    }

    /// Reads the store in `dir`: empty when there is none; a file that cannot be
    /// read is renamed aside and the returned note says so.
    pub fn open(dir: &Path) -> (Self, Option<String>) {
        let path = dir.join(EXPERIENCE_FILE);
        let why = match std::fs::read(&path) {
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => return (Self::empty(), None),
            Err(e) => format!("unreadable ({e})"),
            Ok(bytes) => match serde_json::from_slice::<ExperienceStore>(&bytes) {
                Ok(s) if s.version != EXPERIENCE_VERSION => {
                    format!("format version {}, this build reads {EXPERIENCE_VERSION} (version 2 keeps each part's insertion procedure, the order and the holders beside the ways)", s.version)
                }
                Ok(s) => match s.invalid_class() {
                    None => return (s, None),
                    Some(c) => format!("inconsistent (class {c}: its prototype is not width × height cells of 0 and 1)"),
                },
                Err(e) => format!("corrupt ({e})"),
            },
        };
        let aside = set_aside_name(dir, EXPERIENCE_FILE);
        let moved = std::fs::rename(&path, &aside).is_ok();
        let note = format!(
            "experience store {} is {why}; {} and starting without experience",
            path.display(),
            if moved {
                format!("set aside as {}", aside.display())
            } else {
                "left where it is".into()
            }
        );
        (Self::empty(), Some(note))
    }

    /// The first class whose prototype does not fit its size, if any.
    fn invalid_class(&self) -> Option<u32> {
        self.classes
            .iter()
            .find(|(_, c)| {
                c.prototype.len() != c.width as usize * c.height as usize
                    || c.prototype.bytes().any(|b| b != b'0' && b != b'1')
            })
            .map(|(&k, _)| k)
    }

    /// The store as its file holds it.
    pub fn to_json(&self) -> String {
        serde_json::to_string(self).expect("the store always serializes")
    }

    /// Writes the store atomically (temporary file, sync, rename).
    pub fn save(&self, dir: &Path) -> Result<(), StoreError> {
        let path = dir.join(EXPERIENCE_FILE);
        cell_shared::atomic_file::write_atomically(&path, self.to_json().as_bytes())
            .map_err(|cause| StoreError { path, cause })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn path(n: u16) -> Vec<Voxel> {
        (0..=n).map(|x| (x, 0, 0)).collect()
    }

    fn result(p: Vec<Voxel>, used: bool, kept: f64) -> PhaseResult {
        PhaseResult {
            path: p,
            used_plan: used,
            kept,
            whole: true,
        }
    }

    const MAP: (&[u8], u16, u16) = (&[0, 1, 0, 0], 2, 2);

    #[test]
    fn better_plans_replace_worse_and_failing_ones_lose_their_standing() {
        let mut s = ExperienceStore::empty();
        s.record(3, MAP, 0, Phase::Fetch, result(path(10), false, 0.0));
        let plan = |s: &ExperienceStore| {
            s.class(3)
                .and_then(|c| c.plan(0, Phase::Fetch))
                .cloned()
                .expect("plan")
        };
        assert_eq!(plan(&s).cost, 10);
        s.record(3, MAP, 0, Phase::Fetch, result(path(7), true, 0.9));
        assert_eq!(
            (plan(&s).cost, plan(&s).successes),
            (7, 2),
            "shorter replaces, success counted"
        );
        s.record(3, MAP, 0, Phase::Fetch, result(path(9), true, 0.8));
        assert_eq!(
            plan(&s).cost,
            7,
            "a longer path does not replace a shorter plan"
        );
        for _ in 0..5 {
            s.record(3, MAP, 0, Phase::Fetch, result(path(12), true, 0.1));
        }
        let p = plan(&s);
        assert!(
            p.standing() >= -1,
            "a plan that kept failing gave way: {p:?}"
        );
        assert_eq!(p.cost, 12);
        assert_eq!(s.class(3).map(|c| c.prototype.as_str()), Some("0100"));
    }

    #[test]
    fn what_the_top_view_hides_is_learnt_and_what_was_met_wins_over_what_was_taught() {
        let mut mine = Hidden::default();
        assert!(mine.found((1, 1, 0), true) && !mine.found((1, 1, 0), true));
        assert!(mine.found((2, 1, 0), false));
        assert!(mine.found((1, 1, 0), false), "found free after all");
        assert!(!mine.solid.contains(&(1, 1, 0)) && mine.free.contains(&(1, 1, 0)));
        let taught = Hidden {
            solid: [(1, 1, 0), (5, 5, 5)].into(),
            free: [(2, 1, 0), (6, 6, 6)].into(),
        };
        assert!(mine.adopt(&taught));
        assert!(!mine.solid.contains(&(1, 1, 0)), "its own finding wins");
        assert!(mine.solid.contains(&(5, 5, 5)) && mine.free.contains(&(6, 6, 6)));
        assert!(!mine.adopt(&taught), "nothing new the second time");
        let mut store = ExperienceStore::empty();
        assert!(store.learn_hidden(3, (&[0, 1], 2, 1), (1, 0, 2), true));
        assert!(store.classes[&3].hidden.solid.contains(&(1, 0, 2)));
    }

    #[test]
    fn a_piece_of_a_way_is_not_filed_and_replaces_no_plan() {
        let mut s = ExperienceStore::empty();
        let piece = |used| PhaseResult {
            whole: false,
            ..result(path(1), used, 1.0)
        };
        assert!(!s.record(3, MAP, 0, Phase::Carry, piece(false)));
        assert!(s.class(3).is_none_or(|c| c.plan(0, Phase::Carry).is_none()));
        s.record(3, MAP, 0, Phase::Carry, result(path(10), false, 0.0));
        assert!(!s.record(3, MAP, 0, Phase::Carry, piece(true)));
        let plan = s
            .class(3)
            .and_then(|c| c.plan(0, Phase::Carry))
            .expect("plan");
        assert_eq!(
            (plan.cost, plan.successes),
            (10, 2),
            "kept, its use counted"
        );
    }

    #[test]
    fn persists_and_sets_aside_a_corrupt_store() {
        let dir = std::env::temp_dir().join(format!("experience-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).expect("dir");
        let mut s = ExperienceStore::empty();
        s.record(1, MAP, 2, Phase::Carry, result(path(4), false, 0.0));
        s.save(&dir).expect("saves");
        let (again, note) = ExperienceStore::open(&dir);
        assert_eq!((again, note), (s, None), "a restart keeps the experience");
        std::fs::write(dir.join(EXPERIENCE_FILE), [b'{', 0xff, 0xfe]).expect("write");
        let (empty, note) = ExperienceStore::open(&dir);
        assert!(empty.classes.is_empty());
        let note = note.expect("reported");
        assert!(
            note.contains("corrupt") && note.contains("set aside"),
            "{note}"
        );
        let aside = std::fs::read_dir(&dir)
            .expect("dir")
            .flatten()
            .filter(|e| e.file_name().to_string_lossy().contains("unreadable"))
            .count();
        assert_eq!(aside, 1, "never silently lost");
        // A store that parses but whose prototype does not fit is set aside too.
        let mut bad = ExperienceStore::empty();
        bad.record(1, MAP, 0, Phase::Fetch, result(path(3), false, 0.0));
        if let Some(c) = bad.classes.get_mut(&1) {
            c.prototype.pop();
        }
        bad.save(&dir).expect("saves");
        let (empty, note) = ExperienceStore::open(&dir);
        assert!(empty.classes.is_empty() && note.expect("reported").contains("inconsistent"));
        let _ = std::fs::remove_dir_all(&dir);
    }
}
