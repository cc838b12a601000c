//! Four values side by side, so that the pair kernel evaluates four pairs with the same
//! instructions and no data-dependent branch (the compiler turns the per-lane loops into vector
//! operations).
//!
//! Every operation is the IEEE operation of one lane, and a choice between two results is a
//! select of bits, never a blend by arithmetic: a lane computes exactly what the scalar code
//! computes for its pair, bit for bit, which keeps results independent of how pairs are batched.

use std::ops::{Add, BitAnd, BitOr, Div, Mul, Neg, Not, Sub};
use wide::{f64x4, CmpEq, CmpGe, CmpGt, CmpLe, CmpLt};

/// Pairs evaluated together.
pub const LANES: usize = 4;

/// One f64 per lane.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct F4(f64x4);

/// One condition per lane: all bits set where it holds.
#[derive(Debug, Clone, Copy)]
pub struct M4(f64x4);

/// One vector per lane, as three lanes of components.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct V4 {
    pub x: F4,
    pub y: F4,
    pub z: F4,
}

impl F4 {
    #[inline(always)]
    pub fn new(v: [f64; LANES]) -> Self {
        Self(f64x4::new(v))
    }

    #[inline(always)]
    pub fn splat(v: f64) -> Self {
        Self(f64x4::splat(v))
    }

    #[inline(always)]
    pub fn to_array(self) -> [f64; LANES] {
        self.0.to_array()
    }

    #[inline(always)]
    pub fn sqrt(self) -> Self {
        Self(self.0.sqrt())
    }

    /// `f64::max` in every lane: a NaN gives the other operand.
    #[inline(always)]
    pub fn max(self, o: Self) -> Self {
        let larger = self.lt(o).select(o, self);
        self.is_nan().select(o, larger)
    }

    /// `f64::min` in every lane: a NaN gives the other operand.
    #[inline(always)]
    pub fn min(self, o: Self) -> Self {
        let smaller = o.lt(self).select(o, self);
        self.is_nan().select(o, smaller)
    }

    #[inline(always)]
    pub fn abs(self) -> Self {
        Self(self.0.abs())
    }

    /// `f64::clamp` in every lane (a NaN stays NaN).
    #[inline(always)]
    pub fn clamp(self, lo: f64, hi: f64) -> Self {
        let (lo, hi) = (F4::splat(lo), F4::splat(hi));
        let raised = self.lt(lo).select(lo, self);
        raised.gt(hi).select(hi, raised)
    }

    #[inline(always)]
    fn is_nan(self) -> M4 {
        M4(self.0.is_nan())
    }

    #[inline(always)]
    pub fn lt(self, o: Self) -> M4 {
        M4(self.0.cmp_lt(o.0))
    }

    #[inline(always)]
    pub fn le(self, o: Self) -> M4 {
        M4(self.0.cmp_le(o.0))
    }

    #[inline(always)]
    pub fn gt(self, o: Self) -> M4 {
        M4(self.0.cmp_gt(o.0))
    }

    #[inline(always)]
    pub fn ge(self, o: Self) -> M4 {
        M4(self.0.cmp_ge(o.0))
    }

    /// `==` in every lane (false where either is NaN).
    #[inline(always)]
    pub fn eq(self, o: Self) -> M4 {
        M4(self.0.cmp_eq(o.0))
    }
}

impl M4 {
    /// `yes` where the condition holds, else `no`, bit for bit.
    #[inline(always)]
    pub fn select(self, yes: F4, no: F4) -> F4 {
        F4(self.0.blend(yes.0, no.0))
    }

    #[inline(always)]
    pub fn select_v(self, yes: V4, no: V4) -> V4 {
        V4 {
            x: self.select(yes.x, no.x),
            y: self.select(yes.y, no.y),
            z: self.select(yes.z, no.z),
        }
    }

    /// Whether the condition holds in any lane.
    #[inline(always)]
    pub fn any(self) -> bool {
        self.0.any()
    }

    #[inline(always)]
    pub fn holds(self, lane: usize) -> bool {
        self.0.move_mask() & (1 << lane) != 0
    }
}

impl BitAnd for M4 {
    type Output = Self;
    #[inline(always)]
    fn bitand(self, o: Self) -> Self {
        Self(self.0 & o.0)
    }
}

impl BitOr for M4 {
    type Output = Self;
    #[inline(always)]
    fn bitor(self, o: Self) -> Self {
        Self(self.0 | o.0)
    }
}

impl Not for M4 {
    type Output = Self;
    #[inline(always)]
    fn not(self) -> Self {
        Self(!self.0)
    }
}

macro_rules! lane_op {
    ($tr:ident, $f:ident, $op:tt) => {
        impl $tr for F4 {
            type Output = F4;
            #[inline(always)]
            fn $f(self, o: F4) -> F4 {
                F4(self.0 $op o.0)
            }
        }
        impl $tr<f64> for F4 {
            type Output = F4;
            #[inline(always)]
            fn $f(self, o: f64) -> F4 {
                F4(self.0 $op f64x4::splat(o))
            }
        }
        impl $tr<F4> for f64 {
            type Output = F4;
            #[inline(always)]
            fn $f(self, o: F4) -> F4 {
                F4(f64x4::splat(self) $op o.0)
            }
        }
        impl $tr for V4 {
            type Output = V4;
            #[inline(always)]
            fn $f(self, o: V4) -> V4 {
                V4 { x: self.x $op o.x, y: self.y $op o.y, z: self.z $op o.z }
            }
        }
    };
}

lane_op!(Add, add, +);
lane_op!(Sub, sub, -);
lane_op!(Mul, mul, *);
lane_op!(Div, div, /);

/// Flips the sign bit, as scalar negation does (wide's `0 − x` would turn −0 into +0).
impl Neg for F4 {
    type Output = F4;
    #[inline(always)]
    fn neg(self) -> F4 {
        F4(self.0 ^ f64x4::splat(-0.0))
    }
}

impl Neg for V4 {
    type Output = V4;
    #[inline(always)]
    fn neg(self) -> V4 {
        V4 {
            x: -self.x,
            y: -self.y,
            z: -self.z,
        }
    }
}

/// A vector scaled by one value per lane (or one for all), component by component, as
/// `f64 * DVec3` and `DVec3 / f64` do.
macro_rules! scale {
    ($tr:ident, $f:ident, $op:tt, $s:ty) => {
        impl $tr<$s> for V4 {
            type Output = V4;
            #[inline(always)]
            fn $f(self, s: $s) -> V4 {
                V4 { x: self.x $op s, y: self.y $op s, z: self.z $op s }
            }
        }
    };
    (left $s:ty) => {
        impl Mul<V4> for $s {
            type Output = V4;
            #[inline(always)]
            fn mul(self, v: V4) -> V4 {
                V4 { x: self * v.x, y: self * v.y, z: self * v.z }
            }
        }
    };
}

scale!(Mul, mul, *, F4);
scale!(Mul, mul, *, f64);
scale!(Div, div, /, F4);
scale!(left F4);
scale!(left f64);

impl V4 {
    pub const ZERO: V4 = V4 {
        x: F4(f64x4::ZERO),
        y: F4(f64x4::ZERO),
        z: F4(f64x4::ZERO),
    };

    /// Lane l holds `f(l)`.
    #[inline(always)]
    pub fn gather(f: impl Fn(usize) -> glam::DVec3) -> Self {
        let v: [glam::DVec3; LANES] = std::array::from_fn(f);
        V4 {
            x: F4::new(std::array::from_fn(|l| v[l].x)),
            y: F4::new(std::array::from_fn(|l| v[l].y)),
            z: F4::new(std::array::from_fn(|l| v[l].z)),
        }
    }

    /// The four vectors.
    #[inline(always)]
    pub fn lanes(&self) -> [glam::DVec3; LANES] {
        let (x, y, z) = (self.x.to_array(), self.y.to_array(), self.z.to_array());
        std::array::from_fn(|l| glam::DVec3::new(x[l], y[l], z[l]))
    }

    /// The same sum as `DVec3::dot`: (x·x') + (y·y') + (z·z'), left to right.
    #[inline(always)]
    pub fn dot(self, o: V4) -> F4 {
        self.x * o.x + self.y * o.y + self.z * o.z
    }

    #[inline(always)]
    pub fn length_squared(self) -> F4 {
        self.dot(self)
    }

    /// The same terms as `DVec3::cross`.
    #[inline(always)]
    pub fn cross(self, o: V4) -> V4 {
        V4 {
            x: self.y * o.z - o.y * self.z,
            y: self.z * o.x - o.z * self.x,
            z: self.x * o.y - o.x * self.y,
        }
    }

    /// Where the vector is not (0, 0, 0), as `DVec3 != DVec3::ZERO` (−0 counts as zero, NaN
    /// as not zero).
    #[inline(always)]
    pub fn nonzero(self) -> M4 {
        let z = F4::splat(0.0);
        !(self.x.eq(z) & self.y.eq(z) & self.z.eq(z))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::DVec3;

    /// Values where lanes and scalars could part: signed zeros, NaN, infinities, tiny and huge.
    const AWKWARD: [f64; 12] = [
        1.5,
        -0.0,
        0.0,
        f64::NAN,
        3.0e-300,
        -7.0,
        f64::INFINITY,
        f64::NEG_INFINITY,
        0.1,
        -2.5e-9,
        1e300,
        4.9e-324,
    ];

    fn bits(v: F4) -> [u64; LANES] {
        v.to_array().map(f64::to_bits)
    }

    #[test]
    fn every_lane_operation_is_the_scalar_one() {
        for n in 0..AWKWARD.len() {
            let a = std::array::from_fn(|l| AWKWARD[(n + l) % AWKWARD.len()]);
            for &b0 in &AWKWARD {
                let b = std::array::from_fn(|l| {
                    if l == 0 {
                        b0
                    } else {
                        AWKWARD[(n + 3 * l) % 12]
                    }
                });
                let (fa, fb) = (F4::new(a), F4::new(b));
                let want =
                    |f: fn(f64, f64) -> f64| std::array::from_fn(|l| f(a[l], b[l]).to_bits());
                assert_eq!(bits(fa + fb), want(|x, y| x + y));
                assert_eq!(bits(fa - fb), want(|x, y| x - y));
                assert_eq!(bits(fa * fb), want(|x, y| x * y));
                assert_eq!(bits(fa / fb), want(|x, y| x / y));
                assert_eq!(bits(fa.max(fb)), want(f64::max), "max({a:?}, {b:?})");
                assert_eq!(bits(fa.min(fb)), want(f64::min), "min({a:?}, {b:?})");
                assert_eq!(bits(-fa), want(|x, _| -x));
                assert_eq!(bits(fa.sqrt()), want(|x, _| x.sqrt()));
                assert_eq!(bits(fa.abs()), want(|x, _| x.abs()));
                assert_eq!(bits(fa.clamp(0.0, 1.0)), want(|x, _| x.clamp(0.0, 1.0)));
                let pick = |m: M4| bits(m.select(fa, fb));
                let when = |c: fn(f64, f64) -> bool| {
                    std::array::from_fn(|l| if c(a[l], b[l]) { a[l] } else { b[l] }.to_bits())
                };
                assert_eq!(pick(fa.lt(fb)), when(|x, y| x < y));
                assert_eq!(pick(fa.le(fb)), when(|x, y| x <= y));
                assert_eq!(pick(fa.gt(fb)), when(|x, y| x > y));
                assert_eq!(pick(fa.ge(fb)), when(|x, y| x >= y));
                assert_eq!(pick(fa.eq(fb)), when(|x, y| x == y));
                assert_eq!(pick(!fa.eq(fb)), when(|x, y| x != y));
                let both = fa.lt(fb) & fa.gt(F4::splat(0.0));
                for l in 0..LANES {
                    assert_eq!(both.holds(l), a[l] < b[l] && a[l] > 0.0);
                }
                assert_eq!(both.any(), (0..LANES).any(|l| a[l] < b[l] && a[l] > 0.0));
            }
        }
    }

    #[test]
    fn vectors_repeat_glam() {
        let u = [
            DVec3::new(1.0, 2.0, 3.0),
            DVec3::new(-0.1, 0.7, 1e-9),
            DVec3::new(0.0, -0.0, 0.0),
            DVec3::new(3.3, f64::NAN, 5.5),
        ];
        let w = [
            DVec3::new(0.3, -2.0, 9.0),
            DVec3::new(1.1, 0.2, -0.3),
            DVec3::new(5.0, 6.0, 7.0),
            DVec3::new(-1.0, 1.0 / 3.0, 2.0),
        ];
        let (vu, vw) = (V4::gather(|l| u[l]), V4::gather(|l| w[l]));
        let (dot, cross) = (vu.dot(vw).to_array(), vu.cross(vw).lanes());
        for l in 0..LANES {
            assert_eq!(dot[l].to_bits(), u[l].dot(w[l]).to_bits());
            let want = u[l].cross(w[l]).to_array().map(f64::to_bits);
            assert_eq!(cross[l].to_array().map(f64::to_bits), want);
            assert_eq!(vu.nonzero().holds(l), u[l] != DVec3::ZERO);
            assert_eq!(
                vu.lanes()[l].to_array().map(f64::to_bits),
                u[l].to_array().map(f64::to_bits)
            );
        }
    }
}
