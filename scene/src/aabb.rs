//! Axis-aligned bounding boxes.

use std::borrow::Borrow;

use glam::Vec3;
use serde::{Deserialize, Serialize};

/// An axis-aligned bounding box in world space.
///
/// The *empty* box ([`Aabb::empty`]) has `min = +inf` and `max = -inf`, so that
/// the union with any other box is that box. Its [`extent`](Aabb::extent) and
/// [`center`](Aabb::center) are zero.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Aabb {
    /// The minimum corner.
    pub min: Vec3,
    /// The maximum corner.
    pub max: Vec3,
}

impl Default for Aabb {
    /// The empty box.
    fn default() -> Self {
        Aabb::empty()
    }
}

impl Aabb {
    /// A box from its two corners (taken as given; `min` should not exceed
    /// `max`).
    pub fn new(min: Vec3, max: Vec3) -> Self {
        Aabb { min, max }
    }

    /// The empty box: contains nothing, neutral element of [`union`](Aabb::union).
    pub fn empty() -> Self {
        Aabb {
            min: Vec3::INFINITY,
            max: Vec3::NEG_INFINITY,
        }
    }

    /// The smallest box containing all `points` (empty if there are none).
    pub fn from_points<I: IntoIterator<Item = Vec3>>(points: I) -> Self {
        points
            .into_iter()
            .fold(Aabb::empty(), |b, p| b.including(p))
    }

    /// Whether the box contains no point at all (any `min` component greater
    /// than the matching `max` component, or a NaN).
    pub fn is_empty(&self) -> bool {
        !(self.min.x <= self.max.x && self.min.y <= self.max.y && self.min.z <= self.max.z)
    }

    /// The smallest box containing both `self` and `other`. Accepts an
    /// `Aabb` or an `&Aabb`.
    pub fn union(&self, other: impl Borrow<Aabb>) -> Aabb {
        let other = other.borrow();
        Aabb {
            min: self.min.min(other.min),
            max: self.max.max(other.max),
        }
    }

    /// The smallest box containing `self` and the point `p`.
    pub fn including(&self, p: Vec3) -> Aabb {
        Aabb {
            min: self.min.min(p),
            max: self.max.max(p),
        }
    }

    /// Edge lengths `max - min`; zero for the empty box.
    pub fn extent(&self) -> Vec3 {
        if self.is_empty() {
            Vec3::ZERO
        } else {
            self.max - self.min
        }
    }

    /// The centre point; the origin for the empty box.
    pub fn center(&self) -> Vec3 {
        if self.is_empty() {
            Vec3::ZERO
        } else {
            (self.min + self.max) * 0.5
        }
    }

    /// Whether `p` lies inside the box or on its boundary.
    pub fn contains(&self, p: Vec3) -> bool {
        p.cmpge(self.min).all() && p.cmple(self.max).all()
    }

    /// The box grown by `amount` on every side (shrunk if negative).
    pub fn padded(&self, amount: f32) -> Aabb {
        if self.is_empty() {
            return *self;
        }
        Aabb {
            min: self.min - Vec3::splat(amount),
            max: self.max + Vec3::splat(amount),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    #[allow(clippy::needless_borrows_for_generic_args)] // both forms on purpose
    fn empty_is_neutral() {
        let b = Aabb::new(Vec3::splat(-1.0), Vec3::ONE);
        assert_eq!(Aabb::empty().union(b), b);
        assert_eq!(b.union(&Aabb::empty()), b);
        assert!(Aabb::empty().is_empty());
        assert_eq!(Aabb::empty().extent(), Vec3::ZERO);
        assert_eq!(Aabb::empty().center(), Vec3::ZERO);
    }

    #[test]
    fn union_extent_center() {
        let a = Aabb::new(Vec3::ZERO, Vec3::ONE);
        let b = Aabb::new(Vec3::new(2.0, -1.0, 0.5), Vec3::new(3.0, 0.0, 0.75));
        let u = a.union(b);
        assert_eq!(u.min, Vec3::new(0.0, -1.0, 0.0));
        assert_eq!(u.max, Vec3::new(3.0, 1.0, 1.0));
        assert_eq!(u.extent(), Vec3::new(3.0, 2.0, 1.0));
        assert_eq!(u.center(), Vec3::new(1.5, 0.0, 0.5));
        assert!(u.contains(Vec3::new(1.0, 0.0, 0.5)));
        assert!(!u.contains(Vec3::new(4.0, 0.0, 0.5)));
        assert_eq!(Aabb::from_points([Vec3::ONE, Vec3::ZERO]), a);
        assert_eq!(a.padded(1.0).extent(), Vec3::splat(3.0));
    }
}
