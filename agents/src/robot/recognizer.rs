//! The robot's recognition: its own AFS network, kept in its experience folder.
//! It starts from the network it saved last time, else from the cell's trained
//! model, else empty; every new work-space map is one working-mode presentation,
//! and the network is saved (atomically) after each.

use crate::recognition::{model_file, AfsNetwork, AfsParams, BinaryMap, Presentation};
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
            });
        }
        Ok(Self {
            network: AfsNetwork::new(cell.recognition.params(), n, m)?,
            file: None,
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
        if let Some(file) = &self.file {
            if let Err(e) = model_file::save(&self.network, file) {
                warn!("recognition: cannot save the network: {e}");
            }
        }
        Ok((p, xs))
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
