//! The model file: parameters, weights and fire counts of a network, versioned and
//! checksummed. A truncated, corrupt or other-version file is refused whole, never
//! half-loaded; saving writes a temporary file beside the target, syncs it and
//! renames it over, so a crash mid-save leaves the old model.
//!
//! Layout (little endian): magic `CELLAFS\0`, version u32, n u32, m u32,
//! classes u32, alpha f64, l_max u32, beta f64, rho f64, c_max u32, fired
//! u64 × classes, weights f64 × classes × n × m, FNV-1a 64 of all before.

use super::network::AfsNetwork;
use cell_shared::config::AfsParams;
use std::path::{Path, PathBuf};

const MAGIC: &[u8; 8] = b"CELLAFS\0";
/// The model format this build reads and writes. Version 2: networks of the
/// hidden world's maps (the layout is version 1's; what a version-1 network learnt
/// of the open world's maps, with its l_max 6 and rho 0.5, does not carry over).
pub const MODEL_VERSION: u32 = 2;
const HEADER: usize = 8 + 4 + 4 + 4 + 4 + 8 + 4 + 8 + 8 + 4;

/// Why a model could not be read or written.
#[derive(Debug, thiserror::Error)]
pub enum ModelError {
    /// Reading or writing the file failed.
    #[error("model {path}: {cause}")]
    Io {
        path: PathBuf,
        cause: std::io::Error,
    },
    /// Not a model file at all.
    #[error("model {path}: not an AFS model file (bad magic)")]
    NotAModel { path: PathBuf },
    /// Written by another format version.
    #[error("model {path}: format version {found}, this build reads version {MODEL_VERSION} (version 2 networks know the hidden world's maps; an older one learnt another world's)")]
    Version { path: PathBuf, found: u32 },
    /// Shorter or longer than its header says (a torn write, a truncated copy).
    #[error(
        "model {path}: {len} bytes, its header says {expected}: the file is truncated or damaged"
    )]
    Length {
        path: PathBuf,
        len: usize,
        expected: usize,
    },
    /// The checksum does not match the contents.
    #[error("model {path}: checksum mismatch: the file is corrupt")]
    Checksum { path: PathBuf },
    /// The contents are well-formed bytes but not a valid network.
    #[error("model {path}: {message}")]
    Invalid { path: PathBuf, message: String },
}

fn fnv(bytes: &[u8]) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for &b in bytes {
        h ^= b as u64;
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    h
}

/// The bytes of a model.
pub fn encode(net: &AfsNetwork) -> Vec<u8> {
    let p = &net.params;
    let classes = net.classes();
    let mut out = Vec::with_capacity(HEADER + classes * 8 + net.all_weights().len() * 8 + 8);
    out.extend_from_slice(MAGIC);
    out.extend_from_slice(&MODEL_VERSION.to_le_bytes());
    out.extend_from_slice(&(net.n as u32).to_le_bytes());
    out.extend_from_slice(&(net.m as u32).to_le_bytes());
    out.extend_from_slice(&(classes as u32).to_le_bytes());
    out.extend_from_slice(&p.alpha.to_le_bytes());
    out.extend_from_slice(&p.l_max.to_le_bytes());
    out.extend_from_slice(&p.beta.to_le_bytes());
    out.extend_from_slice(&p.rho.to_le_bytes());
    out.extend_from_slice(&p.c_max.to_le_bytes());
    for f in &net.fired {
        out.extend_from_slice(&f.to_le_bytes());
    }
    for w in net.all_weights() {
        out.extend_from_slice(&w.to_le_bytes());
    }
    let sum = fnv(&out);
    out.extend_from_slice(&sum.to_le_bytes());
    out
}

struct Reader<'a> {
    bytes: &'a [u8],
    at: usize,
}

impl Reader<'_> {
    fn take<const N: usize>(&mut self) -> [u8; N] {
        let mut a = [0u8; N];
        a.copy_from_slice(&self.bytes[self.at..self.at + N]);
        self.at += N;
        a
    }
    fn u32(&mut self) -> u32 {
        u32::from_le_bytes(self.take())
    }
    fn u64(&mut self) -> u64 {
        u64::from_le_bytes(self.take())
    }
    fn f64(&mut self) -> f64 {
        f64::from_le_bytes(self.take())
    }
}

/// A model from its bytes; `path` names it in errors.
pub fn decode(bytes: &[u8], path: &Path) -> Result<AfsNetwork, ModelError> {
    let path = path.to_path_buf();
    if bytes.len() < 12 || &bytes[..8] != MAGIC {
        return Err(ModelError::NotAModel { path });
    }
    let mut r = Reader { bytes, at: 8 };
    let version = r.u32();
    if version != MODEL_VERSION {
        return Err(ModelError::Version {
            path,
            found: version,
        });
    }
    if bytes.len() < HEADER + 8 {
        return Err(ModelError::Length {
            path,
            len: bytes.len(),
            expected: HEADER + 8,
        });
    }
    let (n, m, classes) = (r.u32() as usize, r.u32() as usize, r.u32() as usize);
    let expected = classes
        .checked_mul(8)
        .and_then(|f| {
            n.checked_mul(m)?
                .checked_mul(classes)?
                .checked_mul(8)?
                .checked_add(f)
        })
        .and_then(|body| body.checked_add(HEADER + 8));
    let Some(expected) = expected else {
        return Err(ModelError::Invalid {
            path,
            message: format!("impossible sizes {n}x{m}, {classes} classes"),
        });
    };
    if bytes.len() != expected {
        return Err(ModelError::Length {
            path,
            len: bytes.len(),
            expected,
        });
    }
    let (body, sum) = bytes.split_at(bytes.len() - 8);
    let mut s = [0u8; 8];
    s.copy_from_slice(sum);
    if fnv(body) != u64::from_le_bytes(s) {
        return Err(ModelError::Checksum { path });
    }
    let params = AfsParams {
        alpha: r.f64(),
        l_max: r.u32(),
        beta: r.f64(),
        rho: r.f64(),
        c_max: r.u32(),
    };
    let fired = (0..classes).map(|_| r.u64()).collect();
    let weights: Vec<f64> = (0..classes * n * m).map(|_| r.f64()).collect();
    if weights
        .iter()
        .any(|w| !w.is_finite() || !(0.0..=1.0).contains(w))
    {
        return Err(ModelError::Invalid {
            path,
            message: "a weight outside [0, 1]".into(),
        });
    }
    AfsNetwork::from_parts(params, n, m, weights, fired).map_err(|e| ModelError::Invalid {
        path,
        message: e.to_string(),
    })
}

/// Reads a model file.
pub fn load(path: &Path) -> Result<AfsNetwork, ModelError> {
    let bytes = std::fs::read(path).map_err(|cause| ModelError::Io {
        path: path.to_path_buf(),
        cause,
    })?;
    decode(&bytes, path)
}

/// Writes a model file atomically: a crash leaves either the old file or the new.
pub fn save(net: &AfsNetwork, path: &Path) -> Result<(), ModelError> {
    cell_shared::atomic_file::write_atomically(path, &encode(net)).map_err(|cause| ModelError::Io {
        path: path.to_path_buf(),
        cause,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::recognition::shadow::BinaryMap;

    fn trained() -> AfsNetwork {
        let mut net = AfsNetwork::new(AfsParams::default(), 3, 4).expect("valid");
        net.present(
            "a",
            &BinaryMap::new(3, 4, vec![1, 0, 0, 0, 0, 0, 1, 0, 0, 0, 0, 0]),
        )
        .expect("ok");
        net.present(
            "b",
            &BinaryMap::new(3, 4, vec![0, 0, 0, 0, 0, 0, 0, 0, 0, 1, 1, 1]),
        )
        .expect("ok");
        net
    }

    fn dir(test: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("afs-model-{test}-{}", std::process::id()));
        std::fs::create_dir_all(&d).expect("tmp");
        d
    }

    #[test]
    fn round_trips_exactly() {
        let d = dir("rt");
        let path = d.join("m.afs");
        let net = trained();
        save(&net, &path).expect("saves");
        assert_eq!(load(&path).expect("loads"), net);
        let _ = std::fs::remove_dir_all(d);
    }

    #[test]
    fn damaged_files_are_refused_whole() {
        let p = Path::new("m.afs");
        let good = encode(&trained());
        assert!(matches!(
            decode(&good[..good.len() - 3], p),
            Err(ModelError::Length { .. })
        ));
        assert!(matches!(
            decode(&good[..20], p),
            Err(ModelError::Length { .. })
        ));
        let mut flipped = good.clone();
        flipped[HEADER + 20] ^= 0x40;
        assert!(matches!(
            decode(&flipped, p),
            Err(ModelError::Checksum { .. })
        ));
        let mut other = good.clone();
        other[8] = 1;
        let e = decode(&other, p).expect_err("version");
        assert!(e.to_string().contains("format version 1"), "{e}");
        assert!(matches!(
            decode(b"hello world, not a model", p),
            Err(ModelError::NotAModel { .. })
        ));
        assert!(matches!(decode(b"", p), Err(ModelError::NotAModel { .. })));
    }

    #[test]
    fn a_failed_save_leaves_the_old_model() {
        let d = dir("keep");
        let path = d.join("m.afs");
        let net = trained();
        save(&net, &path).expect("saves");
        // Saving into a folder that does not exist fails and touches nothing else.
        let bad = d.join("missing/m.afs");
        assert!(save(&net, &bad).is_err());
        assert_eq!(load(&path).expect("old model intact"), net);
        let leftovers: Vec<_> = std::fs::read_dir(&d)
            .expect("dir")
            .flatten()
            .map(|e| e.file_name())
            .collect();
        assert_eq!(leftovers.len(), 1, "no temporary files left: {leftovers:?}");
        let _ = std::fs::remove_dir_all(d);
    }
}
