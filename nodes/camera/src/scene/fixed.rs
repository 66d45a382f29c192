//! The scene split into what stays from one frame to the next of a cell, the cell's fixed
//! parts (table, walls) and the arm at one pose, and what changes, the objects: the
//! queries that say what of a shadow or a light the objects could change
//! ([`crate::shade`]'s carry, [`crate::ir::Fixed`]).

use parry3d::math::Vector;

use super::{RenderScene, cone};

impl RenderScene {
    /// Whether an object's bounding sphere meets the cone [`Self::area_blockers`] takes
    /// from p to the square light of half side `half` at q: where none does, the cone's
    /// blockers are the cell's and the arm's alone.
    pub fn objects_in_cone(&self, p: Vector, q: Vector, half: f32) -> bool {
        let Some((d, len, spread)) = cone(p, q, half) else { return false };
        self.object_lanes.any_in_cone(p, d, len, spread, |_| true)
    }

    /// Whether an object's bounding sphere meets the segment p q, as [`Self::blocked`]
    /// tests it before the object itself: where none does, only the cell's fixed parts
    /// and the arm can block it.
    pub fn objects_near(&self, p: Vector, q: Vector) -> bool {
        let Some((d, len)) = self.blocked_frame(p, q) else { return false };
        self.object_lanes.any(p, d, len, |_| true)
    }

    /// [`Self::blocked`] by the cell's fixed parts and the arm alone (what a frame can
    /// carry to the next one of the same arm pose).
    pub fn blocked_by_fixed(&self, p: Vector, q: Vector) -> bool {
        self.blocked_frame(p, q).is_some_and(|(d, len)| self.fixed_blocks(p, d, len))
    }

    /// [`Self::blocked`] by the objects alone: `blocked` is this or
    /// [`Self::blocked_by_fixed`].
    pub fn blocked_by_objects(&self, p: Vector, q: Vector) -> bool {
        self.blocked_frame(p, q).is_some_and(|(d, len)| self.objects_block(p, d, len))
    }

    /// Whether the table, a wall or an arm part stands on the segment p + t d, t in
    /// (0, len].
    pub(super) fn fixed_blocks(&self, p: Vector, d: Vector, len: f32) -> bool {
        self.blocked_table(p, d, len)
            || self.blocked_walls(p, d, len)
            || self.any_arm_candidate(p, d, |i| self.item_blocks(i, p, d, len))
    }

    /// Whether an object stands on the segment p + t d, t in (0, len].
    pub(super) fn objects_block(&self, p: Vector, d: Vector, len: f32) -> bool {
        // The lanes passed only the objects whose sphere the segment meets.
        self.object_lanes.any(p, d, len, |i| self.items[i].geom.hits(&self.items[i].pose, p, d, len))
    }

    /// Whether item `i` is a part of the arm (the cell's fixed parts, table and walls,
    /// are no item): what a frame carries over to the next holds only where nothing else
    /// could change it.
    pub fn is_fixed(&self, i: usize) -> bool {
        self.arm_part(i).is_some()
    }

    /// Whether an object's bounding sphere meets the ray o + t d, t up to `max_t`, as
    /// [`Self::cast`] tests it before casting the object: where none does, the ray's
    /// first hit up to `max_t` is on the cell's fixed parts or the arm, the same for every
    /// scene of the same arm.
    pub fn objects_on_ray(&self, o: Vector, d: Vector, max_t: f32) -> bool {
        self.object_lanes.any(o, d, max_t, |_| true)
    }

    /// The item of the arm's part `part` ([`Self::arm_part`]'s inverse).
    pub fn arm_item(&self, part: u32) -> usize {
        self.robot_from + part as usize
    }

    /// Item `i`'s place among the arm's parts, if it is one.
    pub fn arm_part(&self, i: usize) -> Option<u32> {
        i.checked_sub(self.robot_from).map(|k| k as u32)
    }

    /// The bits that fix the arm's parts (each one's place, turn and bounds, in order, and
    /// the links' groups): two scenes of equal keys have the same arm, whatever their
    /// objects.
    pub fn arm_key(&self) -> Vec<u32> {
        let mut key = Vec::new();
        for it in &self.items[self.robot_from..] {
            let (t, q) = (it.pose.translation, it.pose.rotation);
            key.extend(
                [t.x, t.y, t.z, q.x, q.y, q.z, q.w, it.center.x, it.center.y, it.center.z, it.radius].map(f32::to_bits),
            );
        }
        for &(a, b, c, r) in &self.robot_groups {
            key.extend([(a - self.robot_from) as u32, (b - self.robot_from) as u32]);
            key.extend([c.x, c.y, c.z, r].map(f32::to_bits));
        }
        key
    }
}
