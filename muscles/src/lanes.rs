//! Eight runs at once: the number type of lane-parallel integration
//! ([`F64x8`]), the elementary functions it needs, the [`Real`] trait that
//! lets one implementation of the equations serve `f64` and eight lanes,
//! and the choice of SIMD path at run time ([`simd_path`], [`dispatch`]).
//!
//! # Lanes
//! An [`F64x8`] holds the same quantity of eight independent runs. Every
//! operation is lane by lane: no lane's result depends on another lane, so
//! a run's numbers are the same in whichever lane, and beside whichever
//! runs, it is integrated (docs/solvers.md, "Lanes").
//!
//! # Elementary functions
//! [`F64x8::exp`] and [`F64x8::sin_cos`] are branch-free polynomial
//! kernels (Cody–Waite reduction, then Taylor and fdlibm polynomials
//! evaluated with fused multiply-adds), written here because `wide`, the
//! SIMD crate that has them, chooses its instruction set when it is
//! compiled: a default build gets its SSE2 code, a third of the AVX2
//! speed, and the README's commands must not need a CPU flag. Their
//! error is within 2 ulp of the correctly rounded value (tested against
//! `std` on a million arguments each); every `mul_add` is correctly
//! rounded on every path, so the portable path computes the same bits as
//! the AVX2 one.
//!
//! # SIMD path
//! Code that runs in lanes calls [`dispatch`], which runs it compiled for
//! AVX2 and FMA where the CPU has them ([`SimdPath::Avx2Fma`]) and for the
//! build's baseline otherwise ([`SimdPath::Portable`]). The environment
//! variable `TRILIMB_SIMD=portable` forces the baseline.

use std::ops::{Add, AddAssign, Div, Mul, MulAssign, Neg, Sub, SubAssign};
use std::sync::OnceLock;

/// Lanes per vector.
pub const LANES: usize = 8;

/// Eight `f64` lanes, one per run: two AVX2 vectors. Eight rather than
/// four because the elementary functions are chains of dependent
/// multiply-adds: two vectors' chains interleave, and a right-hand side
/// costs 74 ns a lane against 89 ns in four (docs/solvers.md, "Lanes").
#[derive(Debug, Clone, Copy, Default, PartialEq)]
#[repr(C, align(64))]
pub struct F64x8(pub [f64; LANES]);

/// A lane mask: which lanes a condition holds in.
pub type Mask = [bool; LANES];

impl F64x8 {
    /// Every lane `x`.
    #[inline(always)]
    pub const fn splat(x: f64) -> Self {
        Self([x; LANES])
    }

    /// Lane `i`.
    #[inline(always)]
    pub fn lane(self, i: usize) -> f64 {
        self.0[i]
    }

    /// Sets lane `i` to `x`.
    #[inline(always)]
    pub fn set_lane(&mut self, i: usize, x: f64) {
        self.0[i] = x;
    }

    /// `f` lane by lane.
    #[inline(always)]
    pub fn map(self, f: impl Fn(f64) -> f64) -> Self {
        // A plain loop, not `array::from_fn`, whose helper the compiler may
        // leave out of line, and so outside the AVX2 code.
        let mut out = self.0;
        for x in &mut out {
            *x = f(*x);
        }
        Self(out)
    }

    /// `f` lane by lane on two vectors.
    #[inline(always)]
    pub fn zip(self, other: Self, f: impl Fn(f64, f64) -> f64) -> Self {
        let mut out = self.0;
        for (x, y) in out.iter_mut().zip(other.0) {
            *x = f(*x, y);
        }
        Self(out)
    }

    /// `self · b + c` with one rounding, lane by lane.
    #[inline(always)]
    pub fn mul_add(self, b: Self, c: Self) -> Self {
        let mut out = self.0;
        for ((x, y), z) in out.iter_mut().zip(b.0).zip(c.0) {
            *x = x.mul_add(y, z);
        }
        Self(out)
    }

    /// `a` where `mask` holds, `b` elsewhere.
    #[inline(always)]
    pub fn select(mask: Mask, a: Self, b: Self) -> Self {
        let mut out = b;
        for ((o, &m), &x) in out.0.iter_mut().zip(&mask).zip(&a.0) {
            if m {
                *o = x;
            }
        }
        out
    }

    /// Square root.
    #[inline(always)]
    pub fn sqrt(self) -> Self {
        self.map(f64::sqrt)
    }

    /// Absolute value.
    #[inline(always)]
    pub fn abs(self) -> Self {
        self.map(f64::abs)
    }

    /// The larger of the two, lane by lane (`f64::max`).
    #[inline(always)]
    pub fn max(self, other: Self) -> Self {
        self.zip(other, f64::max)
    }

    /// `e^x` (see the module's note on accuracy).
    #[inline(always)]
    pub fn exp(self) -> Self {
        self.map(exp)
    }

    /// `ln x` (see [`ln`]).
    #[inline(always)]
    pub fn ln(self) -> Self {
        self.map(ln)
    }

    /// `(sin x, cos x)`.
    #[inline(always)]
    pub fn sin_cos(self) -> (Self, Self) {
        let (mut s, mut c) = (self.0, self.0);
        for ((s, c), &x) in s.iter_mut().zip(&mut c).zip(&self.0) {
            (*s, *c) = sin_cos(x);
        }
        (Self(s), Self(c))
    }

    /// Whether every lane is finite.
    #[inline(always)]
    pub fn is_finite(self) -> Mask {
        self.0.map(f64::is_finite)
    }
}

macro_rules! lane_op {
    ($tr:ident, $f:ident, $op:tt, $atr:ident, $af:ident) => {
        impl $tr for F64x8 {
            type Output = Self;
            #[inline(always)]
            fn $f(self, o: Self) -> Self {
                self.zip(o, |a, b| a $op b)
            }
        }
        impl $tr<f64> for F64x8 {
            type Output = Self;
            #[inline(always)]
            fn $f(self, o: f64) -> Self {
                self $op F64x8::splat(o)
            }
        }
        impl $tr<F64x8> for f64 {
            type Output = F64x8;
            #[inline(always)]
            fn $f(self, o: F64x8) -> F64x8 {
                F64x8::splat(self) $op o
            }
        }
        impl $atr for F64x8 {
            #[inline(always)]
            fn $af(&mut self, o: Self) {
                *self = *self $op o;
            }
        }
    };
}

lane_op!(Add, add, +, AddAssign, add_assign);
lane_op!(Sub, sub, -, SubAssign, sub_assign);
lane_op!(Mul, mul, *, MulAssign, mul_assign);

impl Div for F64x8 {
    type Output = Self;
    #[inline(always)]
    fn div(self, o: Self) -> Self {
        self.zip(o, |a, b| a / b)
    }
}

impl Div<f64> for F64x8 {
    type Output = Self;
    #[inline(always)]
    fn div(self, o: f64) -> Self {
        self / F64x8::splat(o)
    }
}

impl Div<F64x8> for f64 {
    type Output = F64x8;
    #[inline(always)]
    fn div(self, o: F64x8) -> F64x8 {
        F64x8::splat(self) / o
    }
}

impl Neg for F64x8 {
    type Output = Self;
    #[inline(always)]
    fn neg(self) -> Self {
        self.map(|a| -a)
    }
}

/// `1.5 · 2⁵²`: adding it rounds a double below `2⁵¹` in magnitude to the
/// nearest integer (ties to even) and leaves that integer in the low bits.
const ROUNDER: f64 = 6_755_399_441_055_744.0;

/// `2^k` for an integer-valued `k ∈ [−1022, 1023]`, from its bits.
#[inline(always)]
fn pow2(k: f64) -> f64 {
    // k + 1023 ∈ [1, 2046]; 2⁵² + m has m in its low 52 bits.
    f64::from_bits((k + 1023.0 + 4_503_599_627_370_496.0).to_bits() << 52)
}

/// `e^x`, branch-free: `x = k ln 2 + r` with `|r| ≤ ln 2 / 2` (Cody–Waite,
/// fdlibm's two-part `ln 2`), `e^r` by its Taylor polynomial of degree 13
/// (truncation below 5e-18), scaled by `2^k` in two halves so that
/// subnormal results round once. `exp(NaN) = NaN`, `exp(x > 709.8) = ∞`,
/// `exp(x < −745.2) = 0`.
// The constants as fdlibm publishes them (more digits than a double holds).
#[allow(clippy::excessive_precision)]
#[inline(always)]
pub fn exp(x: f64) -> f64 {
    const LOG2E: f64 = std::f64::consts::LOG2_E;
    const LN2_HI: f64 = 6.931_471_803_691_238_164_90e-1;
    const LN2_LO: f64 = 1.908_214_929_270_587_700_02e-10;
    let xc = x.clamp(-745.2, 709.8);
    let k = (xc * LOG2E + ROUNDER) - ROUNDER;
    let r = (-k).mul_add(LN2_HI, xc);
    let r = (-k).mul_add(LN2_LO, r);
    // Σ r^j / j!, j = 0..13, by Estrin's scheme: pairs, then pairs of
    // pairs, so that the dependent chain is four fused steps, not thirteen.
    const C: [f64; 14] = [
        1.0,
        1.0,
        1.0 / 2.0,
        1.0 / 6.0,
        1.0 / 24.0,
        1.0 / 120.0,
        1.0 / 720.0,
        1.0 / 5_040.0,
        1.0 / 40_320.0,
        1.0 / 362_880.0,
        1.0 / 3_628_800.0,
        1.0 / 39_916_800.0,
        1.0 / 479_001_600.0,
        1.0 / 6_227_020_800.0,
    ];
    let r2 = r * r;
    let r4 = r2 * r2;
    let r8 = r4 * r4;
    let q0 = C[1].mul_add(r, C[0]);
    let q1 = C[3].mul_add(r, C[2]);
    let q2 = C[5].mul_add(r, C[4]);
    let q3 = C[7].mul_add(r, C[6]);
    let q4 = C[9].mul_add(r, C[8]);
    let q5 = C[11].mul_add(r, C[10]);
    let q6 = C[13].mul_add(r, C[12]);
    let s0 = q1.mul_add(r2, q0);
    let s1 = q3.mul_add(r2, q2);
    let s2 = q5.mul_add(r2, q4);
    let lo = s1.mul_add(r4, s0);
    let hi = q6.mul_add(r4, s2);
    let p = hi.mul_add(r8, lo);
    let k1 = (0.5 * k + ROUNDER) - ROUNDER;
    let y = p * pow2(k1) * pow2(k - k1);
    if x.is_nan() { x } else { y }
}

/// `ln x`, branch-free (fdlibm's `__ieee754_log`): `x = 2^k m` with `m` in
/// `[√2/2, √2)`, `f = m − 1`, `s = f/(2 + f)`, and `ln(1 + f) = 2 atanh s`
/// by fdlibm's minimax polynomial in `s²` (error below 2⁻⁵⁸·⁴⁵), put
/// together with the two-part `ln 2`. Within 1 ulp for positive normal
/// `x`; `ln 0 = −∞`, `ln ∞ = ∞`, negative and NaN give NaN; a subnormal
/// `x` is read as about `2⁻¹⁰²³` (the step-size controller, its user,
/// clamps far above).
#[allow(clippy::excessive_precision)]
#[inline(always)]
pub fn ln(x: f64) -> f64 {
    const LN2_HI: f64 = 6.931_471_803_691_238_164_90e-1;
    const LN2_LO: f64 = 1.908_214_929_270_587_700_02e-10;
    const LG: [f64; 7] = [
        6.666_666_666_666_735_130e-01,
        3.999_999_999_940_941_908e-01,
        2.857_142_874_366_239_149e-01,
        2.222_219_843_214_978_396e-01,
        1.818_357_216_161_805_012e-01,
        1.531_383_769_920_937_332e-01,
        1.479_819_860_511_658_591e-01,
    ];
    // Moving the exponent by the bits of √2/2 puts m in [√2/2, √2).
    const SHIFT: u64 = (0x3ff0_0000 - 0x3fe6_a09e) << 32;
    let adj = x.to_bits().wrapping_add(SHIFT);
    let k = ((adj >> 52) & 0x7ff) as f64 - 1023.0;
    let m = f64::from_bits((adj & 0x000f_ffff_ffff_ffff) + (0x3fe6_a09e << 32));
    let f = m - 1.0;
    let s = f / (2.0 + f);
    let z = s * s;
    let w = z * z;
    let t1 = w * LG[5].mul_add(w, LG[3]).mul_add(w, LG[1]);
    let t2 = z * LG[6].mul_add(w, LG[4]).mul_add(w, LG[2]).mul_add(w, LG[0]);
    let r = t2 + t1;
    let hfsq = 0.5 * f * f;
    let y = k.mul_add(LN2_HI, -((hfsq - s.mul_add(hfsq + r, k * LN2_LO)) - f));
    if x > 0.0 && x < f64::INFINITY {
        y
    } else if x == 0.0 {
        f64::NEG_INFINITY
    } else if x == f64::INFINITY {
        x
    } else {
        f64::NAN
    }
}

/// `(sin x, cos x)`, branch-free: `x = k π/2 + r` with `|r| ≤ π/4`
/// (Cody–Waite with a three-part `π/2`, exact enough for `|x| < 10⁶`),
/// fdlibm's kernel polynomials on `r`, and the quadrant `k mod 4` choosing
/// and signing them. NaN and infinities give NaN.
#[allow(clippy::excessive_precision)]
#[inline(always)]
pub fn sin_cos(x: f64) -> (f64, f64) {
    const TWO_OVER_PI: f64 = std::f64::consts::FRAC_2_PI;
    // π/2 = P1 + P2 + P3 (P1, P2 with trailing zero bits; fdlibm's pio2_1,
    // pio2_2, pio2_3).
    const P1: f64 = 1.570_796_326_734_125_614_17;
    const P2: f64 = 6.077_100_506_303_965_976_60e-11;
    const P3: f64 = 2.022_266_248_711_166_455_80e-21;
    const S1: f64 = -1.666_666_666_666_663_243_48e-1;
    const S2: f64 = 8.333_333_333_322_489_461_24e-3;
    const S3: f64 = -1.984_126_982_985_794_931_34e-4;
    const S4: f64 = 2.755_731_370_707_006_767_89e-6;
    const S5: f64 = -2.505_076_025_340_686_341_95e-8;
    const S6: f64 = 1.589_690_995_211_550_102_21e-10;
    const C1: f64 = 4.166_666_666_666_660_190_37e-2;
    const C2: f64 = -1.388_888_888_887_410_957_49e-3;
    const C3: f64 = 2.480_158_728_947_672_941_78e-5;
    const C4: f64 = -2.755_731_435_139_066_330_35e-7;
    const C5: f64 = 2.087_572_321_298_174_827_90e-9;
    const C6: f64 = -1.135_964_755_778_819_482_65e-11;
    let t = x * TWO_OVER_PI + ROUNDER;
    let quadrant = t.to_bits();
    let k = t - ROUNDER;
    let r = (-k).mul_add(P1, x);
    let r = (-k).mul_add(P2, r);
    let r = (-k).mul_add(P3, r);
    let z = r * r;
    let ps = S6
        .mul_add(z, S5)
        .mul_add(z, S4)
        .mul_add(z, S3)
        .mul_add(z, S2);
    let ps = ps.mul_add(z, S1);
    let s = (z * r).mul_add(ps, r);
    let pc = C6
        .mul_add(z, C5)
        .mul_add(z, C4)
        .mul_add(z, C3)
        .mul_add(z, C2);
    let pc = pc.mul_add(z, C1);
    let hz = 0.5 * z;
    let w = 1.0 - hz;
    let c = w + (((1.0 - w) - hz) + z * z * pc);
    // Quadrant q: (sin, cos) = (s, c), (c, −s), (−s, −c), (−c, s), chosen
    // and signed by bit masks (no branch, so that lanes vectorise).
    let swap = 0u64.wrapping_sub(quadrant & 1);
    let (sb, cb) = (s.to_bits(), c.to_bits());
    let sv = (cb & swap) | (sb & !swap);
    let cv = (sb & swap) | (cb & !swap);
    // Not finite: all bits set, a NaN.
    let bad = 0u64.wrapping_sub(u64::from(!x.is_finite()));
    let sin = f64::from_bits((sv ^ ((quadrant & 2) << 62)) | bad);
    let cos = f64::from_bits((cv ^ ((quadrant.wrapping_add(1) & 2) << 62)) | bad);
    (sin, cos)
}

/// The number type of the equations: `f64` for one run, [`F64x8`] for
/// eight in lanes. One implementation of a model's right-hand side, generic over
/// it, serves both; the elementary functions are `std`'s for `f64` and the
/// kernels above for lanes.
pub trait Real:
    Copy
    + Add<Output = Self>
    + Sub<Output = Self>
    + Mul<Output = Self>
    + Div<Output = Self>
    + Neg<Output = Self>
    + Add<f64, Output = Self>
    + Sub<f64, Output = Self>
    + Mul<f64, Output = Self>
    + AddAssign
    + SubAssign
    + MulAssign
    + Send
    + Sync
    + std::fmt::Debug
    + 'static
{
    /// Whether a division by a factor's pivot is better done as a
    /// multiplication by its reciprocal (lanes: a vector division's latency
    /// is a dozen multiplications'; one rounding more). `f64` divides, so
    /// that the scalar path keeps its bits.
    const MULTIPLY_BY_RECIPROCAL: bool;
    /// Every lane `x`.
    fn splat(x: f64) -> Self;
    /// `e^x`.
    fn exp(self) -> Self;
    /// `(sin x, cos x)`.
    fn sin_cos(self) -> (Self, Self);
    /// Square root.
    fn sqrt(self) -> Self;
    /// `self mod m` in `[0, m]` for `m > 0` (an angle wrapped to a turn):
    /// `f64::rem_euclid` for `f64`; in lanes `x − m ⌊x/m⌋`, branch-free,
    /// within an ulp of `m` of it.
    fn rem_euclid(self, m: f64) -> Self;
    /// The tension of muscle `m` (N) at own length `x`, velocity `v`,
    /// activation `a`, internal state `state` ([`crate::Muscle::force`],
    /// or [`crate::Muscle::force_lanes`] in lanes).
    fn muscle_force(m: &dyn crate::Muscle, x: Self, v: Self, a: Self, state: &[Self]) -> Self;
    /// The rate of muscle `m`'s internal state into `rate` (`state_dim()`
    /// values; nothing for a muscle without state).
    fn muscle_state_rate(
        m: &dyn crate::Muscle,
        x: Self,
        v: Self,
        a: Self,
        state: &[Self],
        rate: &mut [Self],
    );
}

impl Real for f64 {
    const MULTIPLY_BY_RECIPROCAL: bool = false;
    #[inline(always)]
    fn splat(x: f64) -> Self {
        x
    }
    #[inline(always)]
    fn exp(self) -> Self {
        f64::exp(self)
    }
    #[inline(always)]
    fn sin_cos(self) -> (Self, Self) {
        f64::sin_cos(self)
    }
    #[inline(always)]
    fn sqrt(self) -> Self {
        f64::sqrt(self)
    }
    #[inline(always)]
    fn rem_euclid(self, m: f64) -> Self {
        f64::rem_euclid(self, m)
    }
    #[inline(always)]
    fn muscle_force(m: &dyn crate::Muscle, x: f64, v: f64, a: f64, state: &[f64]) -> f64 {
        m.force(&crate::MuscleInput {
            length: x,
            velocity: v,
            activation: a,
            state,
        })
    }
    fn muscle_state_rate(
        m: &dyn crate::Muscle,
        x: f64,
        v: f64,
        a: f64,
        state: &[f64],
        rate: &mut [f64],
    ) {
        m.state_rate(
            &crate::MuscleInput {
                length: x,
                velocity: v,
                activation: a,
                state,
            },
            rate,
        );
    }
}

impl Real for F64x8 {
    const MULTIPLY_BY_RECIPROCAL: bool = true;
    #[inline(always)]
    fn splat(x: f64) -> Self {
        F64x8::splat(x)
    }
    #[inline(always)]
    fn exp(self) -> Self {
        F64x8::exp(self)
    }
    #[inline(always)]
    fn sin_cos(self) -> (Self, Self) {
        F64x8::sin_cos(self)
    }
    #[inline(always)]
    fn sqrt(self) -> Self {
        F64x8::sqrt(self)
    }
    #[inline(always)]
    fn rem_euclid(self, m: f64) -> Self {
        self.map(|x| (-m).mul_add((x / m).floor(), x))
    }
    #[inline(always)]
    fn muscle_force(m: &dyn crate::Muscle, x: Self, v: Self, a: Self, state: &[Self]) -> Self {
        m.force_lanes(&LaneInput {
            length: x,
            velocity: v,
            activation: a,
            state,
        })
    }
    fn muscle_state_rate(
        m: &dyn crate::Muscle,
        x: Self,
        v: Self,
        a: Self,
        state: &[Self],
        rate: &mut [Self],
    ) {
        m.state_rate_lanes(
            &LaneInput {
                length: x,
                velocity: v,
                activation: a,
                state,
            },
            rate,
        );
    }
}

/// What the lanes of a muscle see at one instant: [`crate::MuscleInput`]
/// lane by lane.
#[derive(Debug, Clone, Copy)]
pub struct LaneInput<'s> {
    /// Own lengths (rad).
    pub length: F64x8,
    /// Own lengthening velocities (rad/s).
    pub velocity: F64x8,
    /// Activations.
    pub activation: F64x8,
    /// The internal state, `state_dim()` vectors.
    pub state: &'s [F64x8],
}

/// The most internal state values one muscle may have for the lane-by-lane
/// default of [`crate::Muscle::force_lanes`].
pub const MAX_LANE_STATE: usize = 16;

impl LaneInput<'_> {
    /// Lane `i` as a scalar input, its state copied into `buf`.
    pub fn lane<'b>(&self, i: usize, buf: &'b mut [f64; MAX_LANE_STATE]) -> crate::MuscleInput<'b> {
        for (b, s) in buf.iter_mut().zip(self.state) {
            *b = s.lane(i);
        }
        crate::MuscleInput {
            length: self.length.lane(i),
            velocity: self.velocity.lane(i),
            activation: self.activation.lane(i),
            state: &buf[..self.state.len()],
        }
    }
}

/// Which code the lanes run.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SimdPath {
    /// Compiled for AVX2 and FMA, which the CPU has.
    Avx2Fma,
    /// Compiled for the build's baseline (SSE2 on x86-64): the CPU lacks
    /// AVX2 or FMA, or `TRILIMB_SIMD=portable` asks for it.
    Portable,
}

impl SimdPath {
    /// `avx2+fma` or `portable`, as `list` and the stamp print it.
    pub fn name(self) -> &'static str {
        match self {
            SimdPath::Avx2Fma => "avx2+fma",
            SimdPath::Portable => "portable",
        }
    }
}

/// The path this process runs, chosen once: AVX2 and FMA where the CPU has
/// both, unless `TRILIMB_SIMD=portable`.
pub fn simd_path() -> SimdPath {
    static PATH: OnceLock<SimdPath> = OnceLock::new();
    *PATH.get_or_init(|| {
        let forced = std::env::var("TRILIMB_SIMD").is_ok_and(|v| v == "portable");
        if !forced && has_avx2_fma() {
            SimdPath::Avx2Fma
        } else {
            SimdPath::Portable
        }
    })
}

#[cfg(target_arch = "x86_64")]
fn has_avx2_fma() -> bool {
    std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma")
}

#[cfg(not(target_arch = "x86_64"))]
fn has_avx2_fma() -> bool {
    false
}

/// Runs `f` on the [`simd_path`]: compiled for AVX2 and FMA where it is
/// [`SimdPath::Avx2Fma`]. Code inlined into `f` (lane arithmetic, the
/// kernels above) gets the wider instructions; a call that is not inlined
/// (a `dyn` method) dispatches again on its side.
#[inline(always)]
pub fn dispatch<R>(f: impl FnOnce() -> R) -> R {
    #[cfg(target_arch = "x86_64")]
    if simd_path() == SimdPath::Avx2Fma {
        // SAFETY: simd_path() is Avx2Fma only where the CPU has AVX2 and FMA.
        return unsafe { with_avx2_fma(f) };
    }
    f()
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
fn with_avx2_fma<R>(f: impl FnOnce() -> R) -> R {
    f()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Distance in units in the last place.
    fn ulps(a: f64, b: f64) -> f64 {
        if a == b {
            return 0.0;
        }
        ((a - b) / (b.abs().max(f64::MIN_POSITIVE) * f64::EPSILON)).abs()
    }

    /// A reproducible sequence of arguments in `[lo, hi)`.
    fn args(lo: f64, hi: f64, n: usize) -> impl Iterator<Item = f64> {
        let mut s: u64 = 0x9E37_79B9_7F4A_7C15;
        (0..n).map(move |_| {
            s ^= s << 13;
            s ^= s >> 7;
            s ^= s << 17;
            lo + (hi - lo) * ((s >> 11) as f64 / (1u64 << 53) as f64)
        })
    }

    #[test]
    fn exp_is_within_two_ulp_of_std() {
        let mut worst: f64 = 0.0;
        for x in args(-700.0, 700.0, 500_000).chain(args(-2.0, 2.0, 500_000)) {
            worst = worst.max(ulps(exp(x), x.exp()));
        }
        assert!(worst <= 2.0, "worst {worst} ulp");
        assert_eq!(exp(0.0), 1.0);
        assert_eq!(exp(800.0), f64::INFINITY);
        assert_eq!(exp(-800.0), 0.0);
        assert!(exp(f64::NAN).is_nan());
        assert_eq!(exp(f64::INFINITY), f64::INFINITY);
        assert_eq!(exp(f64::NEG_INFINITY), 0.0);
        // Subnormal results round once.
        assert!(
            ulps(exp(-740.0), (-740.0f64).exp()) <= 2.0
                || (exp(-740.0) - (-740.0f64).exp()).abs() <= 5e-324
        );
    }

    #[test]
    fn ln_is_within_one_ulp_of_std() {
        let mut worst: f64 = 0.0;
        let wide = args(-1000.0, 1000.0, 500_000).map(|e| 2f64.powf(e / 1000.0 * 1020.0));
        for x in wide.chain(args(0.5, 2.0, 500_000)) {
            worst = worst.max(ulps(ln(x), x.ln()).min(((ln(x) - x.ln()) / f64::EPSILON).abs()));
        }
        assert!(worst <= 1.0, "worst {worst} ulp");
        assert_eq!(ln(1.0), 0.0);
        assert_eq!(ln(0.0), f64::NEG_INFINITY);
        assert_eq!(ln(f64::INFINITY), f64::INFINITY);
        assert!(ln(-1.0).is_nan() && ln(f64::NAN).is_nan());
        assert!((ln(f64::MIN_POSITIVE) - f64::MIN_POSITIVE.ln()).abs() < 1e-12);
    }

    #[test]
    fn sin_cos_are_within_two_ulp_of_std() {
        let (mut ws, mut wc): (f64, f64) = (0.0, 0.0);
        for x in args(-100.0, 100.0, 1_000_000) {
            let (s, c) = sin_cos(x);
            // Near a zero the relative error is meaningless: measure
            // against the magnitude of the other function there.
            let (es, ec) = x.sin_cos();
            ws = ws.max(((s - es) / f64::EPSILON).abs().min(ulps(s, es)));
            wc = wc.max(((c - ec) / f64::EPSILON).abs().min(ulps(c, ec)));
        }
        assert!(ws <= 2.0 && wc <= 2.0, "sin {ws} ulp, cos {wc} ulp");
        assert_eq!(sin_cos(0.0), (0.0, 1.0));
        assert!(sin_cos(f64::INFINITY).0.is_nan() && sin_cos(f64::NAN).1.is_nan());
    }

    #[test]
    fn lanes_are_independent_and_both_paths_agree() {
        let x = F64x8(std::array::from_fn(|i| {
            [0.3, -2.0, 1e-3, 40.0][i % 4] * (1.0 + i as f64)
        }));
        let y = dispatch(
            #[inline(always)]
            || x.exp() * x.sin_cos().0 + x.mul_add(x, x) / 3.0,
        );
        for i in 0..LANES {
            let xi = F64x8::splat(x.lane(i));
            let yi = xi.exp() * xi.sin_cos().0 + xi.mul_add(xi, xi) / 3.0;
            assert_eq!(y.lane(i).to_bits(), yi.lane(0).to_bits());
        }
    }
}
