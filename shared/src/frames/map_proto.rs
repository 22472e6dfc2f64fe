//! The work-space map as protobuf, for recordings: a map is up to a mebibyte of
//! cells, which JSON spells out number by number; protobuf keeps them as bytes.
//! Message `cell.MapFrame` (proto3): the `MapHeader` fields and `bytes cells`. The
//! schema travels with the recording as a `FileDescriptorSet`, the form Foxglove
//! and other MCAP readers decode protobuf channels by.

use super::{Header, MapHeader};

/// The message's full name (the MCAP schema name).
pub const MAP_PROTO_NAME: &str = "cell.MapFrame";

/// Why bytes are not a `cell.MapFrame`.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum ProtoError {
    /// The bytes end inside a field.
    #[error("truncated at byte {0}")]
    Truncated(usize),
    /// A field has a wire type protobuf does not have (or one this message cannot use).
    #[error("bad wire type {wire} for field {field}")]
    WireType { field: u64, wire: u64 },
    /// A number does not fit its field.
    #[error("field {0} is out of range")]
    Range(u64),
}

// (field number, name, type): 13 = uint32, 4 = uint64, 12 = bytes.
const FIELDS: [(u64, &str, u64); 10] = [
    (1, "contract_version", 13),
    (2, "sender", 13),
    (3, "seq", 4),
    (4, "tick", 4),
    (5, "stamp_ns", 4),
    (6, "episode", 13),
    (7, "width", 13),
    (8, "height", 13),
    (9, "map_seq", 4),
    (10, "cells", 12),
];

fn varint(out: &mut Vec<u8>, mut v: u64) {
    while v >= 0x80 {
        out.push((v as u8) | 0x80);
        v >>= 7;
    }
    out.push(v as u8);
}

fn key(out: &mut Vec<u8>, field: u64, wire: u64) {
    varint(out, field << 3 | wire);
}

fn uint(out: &mut Vec<u8>, field: u64, v: u64) {
    key(out, field, 0);
    varint(out, v);
}

fn bytes(out: &mut Vec<u8>, field: u64, b: &[u8]) {
    key(out, field, 2);
    varint(out, b.len() as u64);
    out.extend_from_slice(b);
}

/// Encodes a map frame.
pub fn encode(h: &MapHeader, cells: &[u8]) -> Vec<u8> {
    let mut out = Vec::with_capacity(cells.len() + 64);
    let hd = &h.header;
    for (field, v) in [
        (1, hd.contract_version as u64),
        (2, hd.sender as u64),
        (3, hd.seq),
        (4, hd.tick),
        (5, hd.stamp_ns),
        (6, h.episode as u64),
        (7, h.width as u64),
        (8, h.height as u64),
        (9, h.map_seq),
    ] {
        uint(&mut out, field, v);
    }
    bytes(&mut out, 10, cells);
    out
}

fn read_varint(b: &[u8], at: &mut usize) -> Result<u64, ProtoError> {
    let mut v = 0u64;
    for shift in (0..64).step_by(7) {
        let byte = *b.get(*at).ok_or(ProtoError::Truncated(*at))?;
        *at += 1;
        v |= ((byte & 0x7F) as u64) << shift;
        if byte & 0x80 == 0 {
            return Ok(v);
        }
    }
    Err(ProtoError::Truncated(*at))
}

/// Decodes a map frame; unknown fields are skipped, as protobuf readers do.
pub fn decode(b: &[u8]) -> Result<(MapHeader, Vec<u8>), ProtoError> {
    let mut h = MapHeader {
        header: Header::default(),
        ..Default::default()
    };
    let mut cells = Vec::new();
    let mut at = 0;
    while at < b.len() {
        let k = read_varint(b, &mut at)?;
        let (field, wire) = (k >> 3, k & 7);
        match wire {
            0 => {
                let v = read_varint(b, &mut at)?;
                let small = |v: u64| u32::try_from(v).map_err(|_| ProtoError::Range(field));
                let side = |v: u64| u16::try_from(v).map_err(|_| ProtoError::Range(field));
                match field {
                    1 => h.header.contract_version = small(v)?,
                    2 => h.header.sender = small(v)?,
                    3 => h.header.seq = v,
                    4 => h.header.tick = v,
                    5 => h.header.stamp_ns = v,
                    6 => h.episode = small(v)?,
                    7 => h.width = side(v)?,
                    8 => h.height = side(v)?,
                    9 => h.map_seq = v,
                    10 => return Err(ProtoError::WireType { field, wire }),
                    _ => {}
                }
            }
            2 => {
                let len = read_varint(b, &mut at)? as usize;
                let end = at
                    .checked_add(len)
                    .filter(|&e| e <= b.len())
                    .ok_or(ProtoError::Truncated(at))?;
                if field == 10 {
                    cells = b[at..end].to_vec();
                } else if (1..=9).contains(&field) {
                    return Err(ProtoError::WireType { field, wire });
                }
                at = end;
            }
            1 => {
                at = at
                    .checked_add(8)
                    .filter(|&e| e <= b.len())
                    .ok_or(ProtoError::Truncated(at))?
            }
            5 => {
                at = at
                    .checked_add(4)
                    .filter(|&e| e <= b.len())
                    .ok_or(ProtoError::Truncated(at))?
            }
            _ => return Err(ProtoError::WireType { field, wire }),
        }
    }
    Ok((h, cells))
}

/// The `google.protobuf.FileDescriptorSet` of `cell.MapFrame`.
pub fn descriptor_set() -> Vec<u8> {
    let mut message = Vec::new();
    bytes(&mut message, 1, b"MapFrame");
    for (number, name, ty) in FIELDS {
        let mut field = Vec::new();
        bytes(&mut field, 1, name.as_bytes());
        uint(&mut field, 3, number);
        uint(&mut field, 4, 1); // LABEL_OPTIONAL
        uint(&mut field, 5, ty);
        bytes(&mut message, 2, &field);
    }
    let mut file = Vec::new();
    bytes(&mut file, 1, b"cell/map_frame.proto");
    bytes(&mut file, 2, b"cell");
    bytes(&mut file, 4, &message);
    bytes(&mut file, 12, b"proto3");
    let mut set = Vec::new();
    bytes(&mut set, 1, &file);
    set
}

#[cfg(test)]
mod tests {
    use super::*;

    fn frame() -> (MapHeader, Vec<u8>) {
        let h = MapHeader {
            header: Header::new(0, 300, 77, 1_700_000_000_123),
            episode: 4,
            width: 3,
            height: 2,
            map_seq: 9,
        };
        (h, vec![0, 1, 1, 0, 0, 1])
    }

    #[test]
    fn a_map_round_trips() {
        let (h, cells) = frame();
        let b = encode(&h, &cells);
        assert_eq!(decode(&b), Ok((h, cells)));
    }

    #[test]
    fn broken_bytes_are_refused_not_trusted() {
        let (h, cells) = frame();
        let b = encode(&h, &cells);
        for cut in 1..b.len() {
            // Any cut either ends between fields (a shorter frame) or is refused.
            if let Ok((_, c)) = decode(&b[..cut]) {
                assert!(c.len() < cells.len() || cut == b.len());
            }
        }
        assert!(decode(&b[..b.len() - 1]).is_err(), "cells cut short");
        assert_eq!(
            decode(&[0x0F]),
            Err(ProtoError::WireType { field: 1, wire: 7 })
        );
        let mut wide = Vec::new();
        uint(&mut wide, 7, 70_000);
        assert_eq!(decode(&wide), Err(ProtoError::Range(7)));
    }

    #[test]
    fn no_bytes_make_the_decoder_panic() {
        let mut rng = crate::rng::SplitMix64::new(9);
        let (h, cells) = frame();
        let good = encode(&h, &cells);
        for _ in 0..2000 {
            let _ = decode(&rng.mutate(&good));
            let noise: Vec<u8> = (0..rng.below(64)).map(|_| rng.next_u64() as u8).collect();
            let _ = decode(&noise);
        }
    }

    #[test]
    fn the_descriptor_names_every_field() {
        let d = descriptor_set();
        for (_, name, _) in FIELDS {
            assert!(
                d.windows(name.len()).any(|w| w == name.as_bytes()),
                "{name}"
            );
        }
        assert!(d.windows(6).any(|w| w == b"proto3"));
    }
}
