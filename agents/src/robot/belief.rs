//! What a robot believes of the work-space. It sees the top view (where something
//! stands, not how high, nor what is under an overhang) and learns the rest voxel
//! by voxel: one it bumped into is solid, one it stood in is free. Nothing is
//! assumed of the voxels around a bump (an obstacle need not stand on the floor:
//! a partition has openings under it, a roof a pocket). What experience holds of
//! a class (the voxels its ways pass through) is believed free too, until a bump
//! says otherwise: descriptive knowledge of the structure, the way through a
//! partition's opening whoever learnt it and from wherever. Voxels experience
//! found solid are dear rather than forbidden (the map may differ there).

/// A voxel (x, y, z).
pub type Voxel = (u16, u16, u16);

#[derive(Debug, Clone)]
pub struct Belief {
    pub width: u16,
    pub height: u16,
    pub z_levels: u16,
    /// Top view: 1 where an obstacle stands.
    map: Vec<u8>,
    /// Known solid voxels, a bit per z level per cell.
    solid: Vec<u32>,
    /// Known free voxels.
    free: Vec<u32>,
    /// Voxels experience says are solid (a bump on an earlier map of the class,
    /// or another robot's): dear, not forbidden, since the map may differ there.
    remembered_solid: Vec<u32>,
}

impl Belief {
    pub fn new(width: u16, height: u16, z_levels: u16, map: &[u8]) -> Self {
        let n = width as usize * height as usize;
        let mut map = map.to_vec();
        map.resize(n, 0);
        Self {
            width,
            height,
            z_levels,
            map,
            solid: vec![0; n],
            free: vec![0; n],
            remembered_solid: vec![0; n],
        }
    }

    fn index(&self, x: u16, y: u16) -> usize {
        y as usize * self.width as usize + x as usize
    }

    pub fn in_grid(&self, x: i32, y: i32, z: i32) -> bool {
        x >= 0
            && y >= 0
            && z >= 0
            && x < self.width as i32
            && y < self.height as i32
            && z < self.z_levels as i32
    }

    /// Whether the top view shows an obstacle at (x, y).
    pub fn obstacle_seen(&self, x: u16, y: u16) -> bool {
        self.map[self.index(x, y)] != 0
    }

    pub fn known_solid(&self, (x, y, z): Voxel) -> bool {
        self.solid[self.index(x, y)] & (1 << z) != 0
    }

    pub fn known_free(&self, (x, y, z): Voxel) -> bool {
        self.free[self.index(x, y)] & (1 << z) != 0
    }

    /// The gripper bumped into `v`: it is solid.
    pub fn bumped(&mut self, (x, y, z): Voxel) {
        let i = self.index(x, y);
        self.solid[i] |= 1 << z;
        self.free[i] &= !(1 << z);
    }

    /// The gripper is in `v` (or a part is seen lying there): it is free.
    pub fn visited(&mut self, (x, y, z): Voxel) {
        let i = self.index(x, y);
        self.free[i] |= 1 << z;
        self.solid[i] &= !(1 << z);
    }

    /// Experience says `v` is free (a way of the class passes through it): believed
    /// unless this episode bumped into it.
    pub fn remembered_free(&mut self, v: Voxel) {
        if self.in_grid(v.0 as i32, v.1 as i32, v.2 as i32) && !self.known_solid(v) {
            let i = self.index(v.0, v.1);
            self.free[i] |= 1 << v.2;
        }
    }

    /// Experience says `v` is solid: avoided unless this episode found it free.
    pub fn remembered_solid(&mut self, v: Voxel) {
        if self.in_grid(v.0 as i32, v.1 as i32, v.2 as i32) && !self.known_free(v) {
            let i = self.index(v.0, v.1);
            self.remembered_solid[i] |= 1 << v.2;
        }
    }

    /// What experience (or another robot) says: `free` voxels, then `solid` ones.
    pub fn remember(
        &mut self,
        free: impl IntoIterator<Item = Voxel>,
        solid: impl IntoIterator<Item = Voxel>,
    ) {
        for v in free {
            self.remembered_free(v);
        }
        for v in solid {
            self.remembered_solid(v);
        }
    }

    fn remembered_as_solid(&self, (x, y, z): Voxel) -> bool {
        self.remembered_solid[self.index(x, y)] & (1 << z) != 0
    }

    /// Cost of entering `v`, `None` if believed solid. A voxel over something the
    /// top view shows, not yet tried, costs more (it may be solid): the robot
    /// prefers what it sees open, and tries the rest when it must.
    pub fn cost(&self, v: Voxel) -> Option<u32> {
        if self.known_solid(v) {
            None
        } else if self.known_free(v) {
            Some(1)
        } else if self.remembered_as_solid(v) {
            Some(1 + REMEMBERED_SOLID_PENALTY)
        } else if !self.obstacle_seen(v.0, v.1) {
            Some(1)
        } else {
            Some(1 + UNKNOWN_PENALTY)
        }
    }
}

/// Extra cost of a voxel whose freedom is unknown.
pub const UNKNOWN_PENALTY: u32 = 3;

/// Extra cost of a voxel experience says is solid: a way round of up to this
/// many moves is taken before it is tried.
pub const REMEMBERED_SOLID_PENALTY: u32 = 40;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_bump_tells_one_voxel_and_a_visit_frees_it() {
        let mut map = vec![0u8; 16];
        map[5] = 1;
        let mut b = Belief::new(4, 4, 4, &map);
        b.bumped((1, 1, 2));
        assert!(b.known_solid((1, 1, 2)));
        assert!(
            !b.known_solid((1, 1, 1)) && !b.known_solid((1, 1, 0)),
            "nothing is assumed below a bump (an opening may be there)"
        );
        assert_eq!(b.cost((1, 1, 2)), None);
        assert_eq!(
            b.cost((1, 1, 0)),
            Some(1 + UNKNOWN_PENALTY),
            "unknown: dearer"
        );
        assert_eq!(
            b.cost((1, 1, 3)),
            Some(1 + UNKNOWN_PENALTY),
            "at every height"
        );
        assert_eq!(b.cost((0, 0, 0)), Some(1), "open in the top view");
        b.visited((1, 1, 0));
        assert_eq!(b.cost((1, 1, 0)), Some(1));
        b.remembered_free((2, 1, 1));
        assert_eq!(b.cost((2, 1, 1)), Some(1), "remembered free");
        b.bumped((2, 1, 1));
        b.remembered_free((2, 1, 1));
        assert_eq!(b.cost((2, 1, 1)), None, "a bump this episode wins");
        b.remembered_free((9, 9, 9));
        b.remembered_solid((0, 1, 0));
        assert_eq!(
            b.cost((0, 1, 0)),
            Some(1 + REMEMBERED_SOLID_PENALTY),
            "remembered solid: dear, not forbidden"
        );
        b.visited((0, 1, 0));
        assert_eq!(b.cost((0, 1, 0)), Some(1), "found free this episode");
        b.remembered_solid((0, 1, 0));
        assert_eq!(b.cost((0, 1, 0)), Some(1), "what this episode found wins");
        b.visited((1, 1, 2));
        assert_eq!(
            b.cost((1, 1, 2)),
            Some(1),
            "a part seen lying there frees it"
        );
    }
}
