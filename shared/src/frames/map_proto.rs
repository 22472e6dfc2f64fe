//! The work-space map as protobuf, for recordings: a map is up to a mebibyte of
//! cells, which JSON spells out number by number; protobuf keeps them as bytes.
//! Message `cell.MapFrame` (proto3): the `MapHeader` fields and `bytes cells`,
//! encoded and decoded by `prost`. The schema travels with the recording as a
//! `FileDescriptorSet` (built with `prost-types`), the form Foxglove and other
//! MCAP readers decode protobuf channels by.

use super::{Header, MapHeader};
use prost::Message;
use prost_types::field_descriptor_proto::{Label, Type};
use prost_types::{DescriptorProto, FieldDescriptorProto, FileDescriptorProto, FileDescriptorSet};

/// The message's full name (the MCAP schema name).
pub const MAP_PROTO_NAME: &str = "cell.MapFrame";

/// Why bytes are not a `cell.MapFrame`.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum ProtoError {
    /// Not protobuf of this message (truncated, a wrong wire type, …).
    #[error("{0}")]
    Decode(String),
    /// A number does not fit its field in the frame.
    #[error("field {0} is out of range")]
    Range(&'static str),
}

/// `cell.MapFrame`. The descriptor below names the same fields and numbers; a
/// test holds the two together.
#[derive(Clone, PartialEq, prost::Message)]
struct MapFrame {
    #[prost(uint32, tag = "1")]
    contract_version: u32,
    #[prost(uint32, tag = "2")]
    sender: u32,
    #[prost(uint64, tag = "3")]
    seq: u64,
    #[prost(uint64, tag = "4")]
    tick: u64,
    #[prost(uint64, tag = "5")]
    stamp_ns: u64,
    #[prost(uint32, tag = "6")]
    episode: u32,
    #[prost(uint32, tag = "7")]
    width: u32,
    #[prost(uint32, tag = "8")]
    height: u32,
    #[prost(uint64, tag = "9")]
    map_seq: u64,
    #[prost(bytes = "vec", tag = "10")]
    cells: Vec<u8>,
}

/// The fields of `cell.MapFrame` for its descriptor: number, name, type.
const FIELDS: [(i32, &str, Type); 10] = [
    (1, "contract_version", Type::Uint32),
    (2, "sender", Type::Uint32),
    (3, "seq", Type::Uint64),
    (4, "tick", Type::Uint64),
    (5, "stamp_ns", Type::Uint64),
    (6, "episode", Type::Uint32),
    (7, "width", Type::Uint32),
    (8, "height", Type::Uint32),
    (9, "map_seq", Type::Uint64),
    (10, "cells", Type::Bytes),
];

/// Encodes a map frame.
pub fn encode(h: &MapHeader, cells: &[u8]) -> Vec<u8> {
    let hd = &h.header;
    MapFrame {
        contract_version: hd.contract_version,
        sender: hd.sender,
        seq: hd.seq,
        tick: hd.tick,
        stamp_ns: hd.stamp_ns,
        episode: h.episode,
        width: h.width as u32,
        height: h.height as u32,
        map_seq: h.map_seq,
        cells: cells.to_vec(),
    }
    .encode_to_vec()
}

/// Decodes a map frame; unknown fields are skipped, as protobuf readers do.
pub fn decode(b: &[u8]) -> Result<(MapHeader, Vec<u8>), ProtoError> {
    let m = MapFrame::decode(b).map_err(|e| ProtoError::Decode(e.to_string()))?;
    let side = |v: u32, name| u16::try_from(v).map_err(|_| ProtoError::Range(name));
    let h = MapHeader {
        header: Header {
            contract_version: m.contract_version,
            sender: m.sender,
            seq: m.seq,
            tick: m.tick,
            stamp_ns: m.stamp_ns,
        },
        episode: m.episode,
        width: side(m.width, "width")?,
        height: side(m.height, "height")?,
        map_seq: m.map_seq,
    };
    Ok((h, m.cells))
}

/// The `google.protobuf.FileDescriptorSet` of `cell.MapFrame`.
pub fn descriptor_set() -> Vec<u8> {
    let field = FIELDS
        .iter()
        .map(|&(number, name, ty)| FieldDescriptorProto {
            name: Some(name.into()),
            number: Some(number),
            label: Some(Label::Optional as i32),
            r#type: Some(ty as i32),
            json_name: Some(name.into()),
            ..Default::default()
        })
        .collect();
    FileDescriptorSet {
        file: vec![FileDescriptorProto {
            name: Some("cell/map_frame.proto".into()),
            package: Some("cell".into()),
            message_type: vec![DescriptorProto {
                name: Some("MapFrame".into()),
                field,
                ..Default::default()
            }],
            syntax: Some("proto3".into()),
            ..Default::default()
        }],
    }
    .encode_to_vec()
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
        assert!(
            matches!(decode(&[0x0F]), Err(ProtoError::Decode(_))),
            "wire type 7"
        );
        // Field 7 (width) as a varint of 70,000: wider than a map side.
        let wide = [7 << 3, 0xF0, 0xA2, 0x04];
        assert_eq!(decode(&wide), Err(ProtoError::Range("width")));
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

    /// The descriptor says what the encoder writes: each field alone, set,
    /// encodes under the descriptor's number with the wire type of its type.
    #[test]
    fn the_descriptor_and_the_encoder_agree_field_by_field() {
        let set = FileDescriptorSet::decode(descriptor_set().as_slice()).expect("a descriptor set");
        let fields = &set.file[0].message_type[0].field;
        assert_eq!(fields.len(), FIELDS.len());
        let empty = MapFrame::default();
        for f in fields {
            let mut m = empty.clone();
            match f.name() {
                "contract_version" => m.contract_version = 1,
                "sender" => m.sender = 1,
                "seq" => m.seq = 1,
                "tick" => m.tick = 1,
                "stamp_ns" => m.stamp_ns = 1,
                "episode" => m.episode = 1,
                "width" => m.width = 1,
                "height" => m.height = 1,
                "map_seq" => m.map_seq = 1,
                "cells" => m.cells = vec![1],
                other => panic!("a field the frame does not have: {other}"),
            }
            let wire = if f.r#type() == Type::Bytes { 2 } else { 0 };
            let key = m.encode_to_vec()[0];
            assert_eq!(key as i32, f.number() << 3 | wire, "{}", f.name());
        }
        assert_eq!(set.file[0].syntax(), "proto3");
    }
}
