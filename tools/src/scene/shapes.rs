//! The view's geometry: voxels of the world placed in the view's frame (one
//! metre a cell, z up, voxel (x, y, z) the unit cube from (x, y, z)), and the
//! Foxglove primitives drawn there.

use super::{timestamp, FRAME};
use cell_shared::frames::{MapHeader, SimState, StructureHeader, TaskStatus};
use foxglove::messages::{
    packed_element_field::NumericType, Color, CubePrimitive, CylinderPrimitive, Grid,
    PackedElementField, Pose, Quaternion, SceneEntity, SceneUpdate, TextPrimitive, Vector2,
    Vector3,
};
use nalgebra::{Isometry3, Point3, UnitQuaternion, Vector3 as V3};

/// Where the centre of voxel (x, y, z) is in the view, at height `dz` above the
/// voxel's centre, turned by `quarter_turns` about z.
fn voxel_pose(x: u16, y: u16, z: f64, dz: f64, quarter_turns: u8) -> Isometry3<f64> {
    Isometry3::from_parts(
        Point3::new(x as f64 + 0.5, y as f64 + 0.5, z + 0.5 + dz).into(),
        UnitQuaternion::from_axis_angle(
            &V3::z_axis(),
            quarter_turns as f64 * std::f64::consts::FRAC_PI_2,
        ),
    )
}

fn pose(p: &Isometry3<f64>) -> Pose {
    let t = p.translation.vector;
    let q = p.rotation.coords;
    Pose {
        position: Some(Vector3 {
            x: t.x,
            y: t.y,
            z: t.z,
        }),
        orientation: Some(Quaternion {
            x: q.x,
            y: q.y,
            z: q.z,
            w: q.w,
        }),
    }
}

fn size(x: f64, y: f64, z: f64) -> Option<Vector3> {
    Some(Vector3 { x, y, z })
}

fn rgba(r: f64, g: f64, b: f64, a: f64) -> Option<Color> {
    Some(Color { r, g, b, a })
}

/// A robot's colour, told apart by id.
fn robot_color(id: u32) -> Option<Color> {
    const PALETTE: [(f64, f64, f64); 6] = [
        (0.12, 0.47, 0.71),
        (0.84, 0.15, 0.16),
        (0.17, 0.63, 0.17),
        (0.58, 0.40, 0.74),
        (0.55, 0.34, 0.29),
        (0.09, 0.75, 0.81),
    ];
    let (r, g, b) = PALETTE[id as usize % PALETTE.len()];
    rgba(r, g, b, 1.0)
}

fn label(at: &Isometry3<f64>, text: String) -> TextPrimitive {
    TextPrimitive {
        pose: Some(pose(at)),
        billboard: true,
        font_size: 14.0,
        scale_invariant: true,
        color: rgba(1.0, 1.0, 1.0, 1.0),
        text,
    }
}

fn entity(id: &str, now_ns: u64) -> SceneEntity {
    SceneEntity {
        timestamp: Some(timestamp(now_ns)),
        frame_id: FRAME.into(),
        id: id.into(),
        ..Default::default()
    }
}

/// The top view as a grid: one byte a cell, 100 where an obstacle stands (what
/// Foxglove's map colours show as occupied), in the plane z = 0.
pub(super) fn grid(h: &MapHeader, cells: &[u8], now_ns: u64) -> Grid {
    let data: Vec<u8> = cells
        .iter()
        .map(|&c| if c != 0 { 100 } else { 0 })
        .collect();
    Grid {
        timestamp: Some(timestamp(now_ns)),
        frame_id: FRAME.into(),
        pose: Some(pose(&Isometry3::identity())),
        column_count: h.width as u32,
        cell_size: Some(Vector2 { x: 1.0, y: 1.0 }),
        row_stride: h.width as u32,
        cell_stride: 1,
        fields: vec![PackedElementField {
            name: "occupied".into(),
            offset: 0,
            r#type: NumericType::Uint8 as i32,
        }],
        data: data.into(),
    }
}

/// The runs of solid levels `lo..hi` of a column, bottom up.
pub(super) fn runs(column: u32, z_levels: u16) -> Vec<(u16, u16)> {
    let mut out = Vec::new();
    let mut z = 0;
    while z < z_levels {
        if column & (1 << z) == 0 {
            z += 1;
            continue;
        }
        let lo = z;
        while z < z_levels && column & (1 << z) != 0 {
            z += 1;
        }
        out.push((lo, z));
    }
    out
}

/// The structure as one box a run of solid voxels: walls that reach the
/// ceiling dark, roofs (runs that start above the floor) brown, the rest grey.
pub(super) fn structure(h: &StructureHeader, columns: &[u32], now_ns: u64) -> SceneUpdate {
    let mut e = entity("structure", now_ns);
    let width = h.width.max(1) as usize;
    for (i, &column) in columns.iter().enumerate() {
        let (x, y) = ((i % width) as u16, (i / width) as u16);
        for (lo, hi) in runs(column, h.z_levels) {
            let tall = (hi - lo) as f64;
            let centre = voxel_pose(x, y, lo as f64, (tall - 1.0) / 2.0, 0);
            let color = match (lo, hi) {
                (0, hi) if hi == h.z_levels => rgba(0.25, 0.25, 0.28, 1.0),
                (0, _) => rgba(0.6, 0.6, 0.62, 1.0),
                _ => rgba(0.55, 0.35, 0.2, 0.85),
            };
            e.cubes.push(CubePrimitive {
                pose: Some(pose(&centre)),
                size: size(1.0, 1.0, tall),
                color,
            });
        }
    }
    e.metadata.push(foxglove::messages::KeyValuePair {
        key: "episode".into(),
        value: h.episode.to_string(),
    });
    SceneUpdate {
        deletions: Vec::new(),
        entities: vec![e],
    }
}

/// The fixture, every robot's gripper and every part that is out of the
/// feeder: lying (yellow), carried under its gripper (orange) or inserted,
/// stacked on the fixture (green). A part is a long box turned as it lies.
pub(super) fn bodies(s: &SimState, now_ns: u64) -> SceneUpdate {
    let mut fixture = entity("fixture", now_ns);
    let at = voxel_pose(s.fixture_x, s.fixture_y, 0.0, 0.0, 0);
    fixture.cylinders.push(CylinderPrimitive {
        pose: Some(pose(&at)),
        size: size(0.9, 0.9, 1.0),
        bottom_scale: 1.0,
        top_scale: 0.7,
        color: rgba(0.2, 0.3, 0.8, 1.0),
    });
    fixture.texts.push(label(
        &voxel_pose(s.fixture_x, s.fixture_y, 0.0, 0.8, 0),
        "fixture".into(),
    ));
    let mut robots = entity("robots", now_ns);
    for r in s.robots().iter().filter(|r| r.registered != 0) {
        let at = voxel_pose(r.x, r.y, r.z as f64, 0.0, 0);
        robots.cubes.push(CubePrimitive {
            pose: Some(pose(&at)),
            size: size(0.8, 0.8, 0.5),
            color: robot_color(r.id),
        });
        robots.texts.push(label(
            &voxel_pose(r.x, r.y, r.z as f64, 0.7, 0),
            format!("robot {}", r.id),
        ));
    }
    let mut parts = entity("parts", now_ns);
    let mut inserted = 0u16;
    for t in s.tasks() {
        let (at, color) = match TaskStatus::from_code(t.status) {
            Some(TaskStatus::Waiting) => (
                voxel_pose(t.part_x, t.part_y, t.part_z as f64, -0.3, t.rot),
                rgba(0.95, 0.8, 0.1, 1.0),
            ),
            Some(TaskStatus::Carried) => match s.robot(t.by) {
                Some(r) => (
                    voxel_pose(r.x, r.y, r.z as f64, -0.4, t.rot),
                    rgba(0.95, 0.5, 0.1, 1.0),
                ),
                None => continue,
            },
            Some(TaskStatus::Inserted) => {
                inserted += 1;
                (
                    voxel_pose(
                        s.fixture_x,
                        s.fixture_y,
                        0.0,
                        0.3 * inserted as f64 + 0.3,
                        0,
                    ),
                    rgba(0.2, 0.75, 0.3, 1.0),
                )
            }
            Some(TaskStatus::Queued) | None => continue,
        };
        parts.cubes.push(CubePrimitive {
            pose: Some(pose(&at)),
            size: size(0.6, 0.3, 0.25),
            color,
        });
    }
    SceneUpdate {
        deletions: Vec::new(),
        entities: vec![fixture, robots, parts],
    }
}
