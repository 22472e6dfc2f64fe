//! The robot's recognition: its own AFS network, kept in its experience folder.
//! It starts from the network it saved last time, else from the cell's trained
//! model, else empty; every new work-space map is one working-mode presentation,
//! and the network is saved (atomically) after each. A robot that starts empty
//! classifies in working mode from the start and keeps the distinct maps it
//! meets; at the `c_max`-th it runs the spec's phases 1–2 once over them (centre
//! seeking, then training) and goes on with the network they give (the live
//! cell's initiation; its experience is filed again under the new classes).

use crate::recognition::{model_file, network, AfsNetwork, AfsParams, BinaryMap, Presentation};
use cell_shared::config::CellConfig;
use std::path::{Path, PathBuf};
use tracing::{info, warn};

/// The robot's network file in its experience folder.
pub const NETWORK_FILE: &str = "afs.model";

/// Why the robot's recognition cannot start.
#[derive(Debug, thiserror::Error)]
pub enum RecognizerError {
    /// The cell's model cannot be read.
    #[error("the cell's recognition model: {0}")]
    Model(#[from] model_file::ModelError),
    /// The model is for other maps than the cell's.
    #[error("{path}: the model is for {n}x{m} maps, the cell's maps are {cn}x{cm}")]
    Size {
        path: PathBuf,
        n: usize,
        m: usize,
        cn: usize,
        cm: usize,
    },
    /// The parameters are out of range.
    #[error(transparent)]
    Network(#[from] crate::recognition::AfsError),
}

#[derive(Debug, Clone)]
pub struct Recognizer {
    pub network: AfsNetwork,
    /// Where the network is saved after each presentation (none: kept in memory).
    file: Option<PathBuf>,
    /// The distinct maps met so far, while the initiation is still to come (a
    /// network that started empty); `None` once it ran, or for a network read
    /// from a file.
    seen: Option<Vec<BinaryMap>>,
}

/// Where the cell file's model is (relative to the cell file).
pub fn cell_model_path(cell: &CellConfig, cell_file: Option<&Path>) -> Option<PathBuf> {
    let model = cell.recognition.model.as_ref()?;
    let path = Path::new(model);
    Some(match cell_file.and_then(Path::parent) {
        Some(dir) if path.is_relative() => dir.join(path),
        _ => path.to_path_buf(),
    })
}

impl Recognizer {
    /// The robot's network: its saved one, else the cell's model, else empty. A
    /// saved network that cannot be read is set aside (renamed, never deleted)
    /// and reported.
    pub fn open(
        cell: &CellConfig,
        cell_file: Option<&Path>,
        agent_dir: &Path,
    ) -> Result<Self, RecognizerError> {
        let file = agent_dir.join(NETWORK_FILE);
        if file.exists() {
            let (n, m) = (cell.grid.height as usize, cell.grid.width as usize);
            match model_file::load(&file)
                .map_err(RecognizerError::from)
                .and_then(|net| check_size(net, &file, n, m))
            {
                Ok(net) => {
                    info!(
                        "recognition: {} classes from {}",
                        net.classes(),
                        file.display()
                    );
                    return Ok(Self {
                        network: net,
                        file: Some(file),
                        seen: None,
                    });
                }
                Err(e) => {
                    let aside =
                        crate::learning::experience::set_aside_name(agent_dir, NETWORK_FILE);
                    let _ = std::fs::rename(&file, &aside);
                    warn!(
                        "recognition: {e}; set aside as {} and starting again",
                        aside.display()
                    );
                }
            }
        }
        Ok(Self {
            file: Some(file),
            ..Self::in_memory(cell, cell_file)?
        })
    }

    /// A network kept in memory only: the cell's model, else empty.
    pub fn in_memory(cell: &CellConfig, cell_file: Option<&Path>) -> Result<Self, RecognizerError> {
        let (n, m) = (cell.grid.height as usize, cell.grid.width as usize);
        if let Some(path) = cell_model_path(cell, cell_file) {
            let net = check_size(model_file::load(&path)?, &path, n, m)?;
            if net.params != cell.recognition.params() {
                info!(
                    "recognition: the model {} brings its own parameters {:?}",
                    path.display(),
                    net.params
                );
            }
            info!(
                "recognition: starting from {} ({} classes)",
                path.display(),
                net.classes()
            );
            return Ok(Self {
                network: net,
                file: None,
                seen: None,
            });
        }
        Ok(Self {
            network: AfsNetwork::new(cell.recognition.params(), n, m)?,
            file: None,
            seen: Some(Vec::new()),
        })
    }

    pub fn params(&self) -> AfsParams {
        self.network.params
    }

    /// One working-mode presentation of a work-space map (row y = `cells[y * m ..]`),
    /// saved at once. Returns the presentation and X*.
    pub fn present(
        &mut self,
        cells: &[u8],
    ) -> Result<(Presentation, Vec<f64>), crate::recognition::AfsError> {
        let x = BinaryMap::new(self.network.n, self.network.m, cells.to_vec());
        self.network.check("work-space map", &x)?;
        let xs = self.network.shadow(&x);
        let p = self.network.present_shadowed(&xs);
        self.save();
        Ok((p, xs))
    }

    /// [`Recognizer::present`] for a map the vision system shows: it counts
    /// toward the initiation, and when it is the `c_max`-th distinct one the
    /// network is trained again over all of them (phases 1–2). Returns the
    /// presentation (on the new network, when it was trained), X*, and whether it
    /// was.
    pub fn present_seen(
        &mut self,
        cells: &[u8],
    ) -> Result<(Presentation, Vec<f64>, bool), crate::recognition::AfsError> {
        let (p, xs) = self.present(cells)?;
        let c_max = self.network.params.c_max as usize;
        let Some(seen) = self.seen.as_mut() else {
            return Ok((p, xs, false));
        };
        if !seen.iter().any(|m| m.cells == cells) {
            seen.push(BinaryMap::new(
                self.network.n,
                self.network.m,
                cells.to_vec(),
            ));
        }
        if seen.len() < c_max {
            return Ok((p, xs, false));
        }
        let maps: Vec<(String, BinaryMap)> = seen
            .iter()
            .enumerate()
            .map(|(i, m)| (format!("map {i}"), m.clone()))
            .collect();
        let trained = network::train(self.network.params, &maps)?;
        info!(
            "recognition: initiation over the {} maps met: {} centres, {} classes (were {})",
            maps.len(),
            trained.centres.len(),
            trained.network.classes(),
            self.network.classes()
        );
        self.network = trained.network;
        self.seen = None;
        self.save();
        let c = self.network.classify_shadowed(&xs);
        let p = Presentation {
            class: c.best.unwrap_or(p.class),
            t: c.t,
            new: false,
        };
        Ok((p, xs, true))
    }

    /// The class the network gives `cells` without learning from them, if one
    /// resonates (T above rho).
    pub fn classify(&self, cells: &[u8]) -> Option<u32> {
        let x = BinaryMap::new(self.network.n, self.network.m, cells.to_vec());
        let c = self.network.classify("prototype", &x).ok()?;
        c.class.map(|k| k as u32)
    }

    /// Whether the initiation is still to come.
    pub fn initiating(&self) -> bool {
        self.seen.is_some()
    }

    fn save(&self) {
        if let Some(file) = &self.file {
            if let Err(e) = model_file::save(&self.network, file) {
                warn!("recognition: cannot save the network: {e}");
            }
        }
    }
}

/// A network read from `path` must be for the cell's n×m maps.
fn check_size(
    net: AfsNetwork,
    path: &Path,
    n: usize,
    m: usize,
) -> Result<AfsNetwork, RecognizerError> {
    if (net.n, net.m) != (n, m) {
        return Err(RecognizerError::Size {
            path: path.to_path_buf(),
            n: net.n,
            m: net.m,
            cn: n,
            cm: m,
        });
    }
    Ok(net)
}

/// X* quantized for `vision/agent`: 0..=255 for 0.0..=1.0.
pub fn quantize(xs: &[f64]) -> Vec<u8> {
    xs.iter()
        .map(|&v| (v.clamp(0.0, 1.0) * 255.0).round() as u8)
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_initiation_runs_at_the_c_max_th_map_and_a_plan_learnt_before_is_found_after() {
        use crate::learning::experience::{Phase, PhaseResult};
        use crate::robot::strategy::Strategy;
        let mut cell = CellConfig::default_cell();
        cell.recognition.c_max = 3;
        let mut r = Recognizer::in_memory(&cell, None).expect("empty network");
        assert!(r.initiating());
        let block = |x0: usize, y0: usize, side: usize| {
            let mut map = vec![0u8; 32 * 32];
            for y in y0..y0 + side {
                for x in x0..x0 + side {
                    map[y * 32 + x] = 1;
                }
            }
            map
        };
        let (a, b, c) = (block(2, 2, 6), block(20, 20, 9), block(2, 22, 4));
        let (pa, _, again) = r.present_seen(&a).expect("a");
        assert!(!again);
        let mut strategy = Strategy::new(1, (2, 1), 1);
        let way = PhaseResult {
            path: vec![(10, 10, 7), (11, 10, 7), (12, 10, 7)],
            used_plan: false,
            kept: 1.0,
            whole: true,
        };
        strategy
            .experience_mut()
            .record(pa.class as u32, (&a, 32, 32), 0, Phase::Fetch, way);
        // The same map again is no new one; the second and third are.
        assert!(!r.present_seen(&a).expect("a again").2);
        assert!(
            !r.present_seen(&b).expect("b").2,
            "two distinct maps of three"
        );
        let (pc, _, trained) = r.present_seen(&c).expect("c");
        assert!(trained && !r.initiating(), "phases 1-2 ran at the third");
        assert_eq!(Some(pc.class as u32), r.classify(&c));
        let moved = strategy.refile(|proto| r.classify(proto));
        let now = r.classify(&a).expect("a has a class on the new network");
        assert_eq!(moved.get(&(pa.class as u32)), Some(&now));
        assert!(
            strategy
                .experience()
                .class(now)
                .and_then(|k| k.plan(0, Phase::Fetch))
                .is_some(),
            "the plan learnt before is found under a's new class"
        );
        // Nothing runs twice.
        assert!(!r.present_seen(&block(14, 2, 5)).expect("d").2);
    }

    #[test]
    fn persists_and_sets_aside_an_unreadable_network() {
        let dir = std::env::temp_dir().join(format!("recognizer-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).expect("dir");
        let cell = CellConfig::default_cell();
        let mut r = Recognizer::open(&cell, None, &dir).expect("empty network");
        let mut map = vec![0u8; 32 * 32];
        map[5 * 32 + 5] = 1;
        let (p, xs) = r.present(&map).expect("present");
        assert!(p.new && xs.len() == 1024);
        let again = Recognizer::open(&cell, None, &dir).expect("reopens");
        assert_eq!(again.network.classes(), 1, "survives a restart");
        std::fs::write(dir.join(NETWORK_FILE), b"garbage").expect("write");
        let fresh = Recognizer::open(&cell, None, &dir).expect("starts again");
        assert_eq!(fresh.network.classes(), 0);
        let aside = std::fs::read_dir(&dir)
            .expect("dir")
            .flatten()
            .filter(|e| e.file_name().to_string_lossy().contains("unreadable"))
            .count();
        assert_eq!(aside, 1, "the unreadable file is kept aside");
        let _ = std::fs::remove_dir_all(&dir);
        assert_eq!(quantize(&[0.0, 0.5, 1.0]), vec![0, 128, 255]);
    }
}
