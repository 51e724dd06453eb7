//! Fixed-step classical Runge-Kutta (RK4). Contract: fixed `h`, no allocation, no adaptivity —
//! the step of a sampled-data loop must cost the same every period.

use crate::lane::Lane;

/// The right-hand side of `x' = f(input, x)` as an RK4 step evaluates it: the time-dependent
/// input once per distinct stage time, and the rates. A trait rather than closures so that the
/// implementations are inlined (`#[inline(always)]` on their methods) into the loop wherever it
/// is compiled, the batch's vector kernels included: closures are left to the inliner, which
/// kept the lanes' rates out of line and so out of the kernels' vector instructions.
pub trait RightHandSide<L, const N: usize> {
    type Input;
    /// The input at stage time `stage` ([`stage_times`]).
    fn input(&self, stage: usize) -> Self::Input;
    /// x' for `input` and state `x`.
    fn rates(&self, input: &Self::Input, x: &[L; N]) -> [L; N];
}

/// `x' = f(t, x)` as a [`RightHandSide`] whose input is the stage time.
struct OfTime<F> {
    f: F,
    times: [f64; 3],
}

impl<F: Fn(f64, &[f64; N]) -> [f64; N], const N: usize> RightHandSide<f64, N> for OfTime<F> {
    type Input = f64;
    #[inline(always)]
    fn input(&self, stage: usize) -> f64 {
        self.times[stage]
    }
    #[inline(always)]
    fn rates(&self, t: &f64, x: &[f64; N]) -> [f64; N] {
        (self.f)(*t, x)
    }
}

/// One RK4 step of `x' = f(t, x)` from `(t, x)` over `h`; returns `x(t + h)`.
#[inline(always)]
pub fn rk4_step<const N: usize>(f: impl Fn(f64, &[f64; N]) -> [f64; N], t: f64, x: &[f64; N], h: f64) -> [f64; N] {
    rk4_step_inputs(&OfTime { f, times: stage_times(t, h) }, x, h)
}

/// The three distinct stage times of an RK4 step from `t`: t, t + h/2, t + h.
#[inline(always)]
pub fn stage_times(t: f64, h: f64) -> [f64; 3] {
    [t, t + 0.5 * h, t + h]
}

/// [`rk4_step`] for a right-hand side `f(input, x)` whose time-dependent input is computed once
/// per distinct stage time ([`RightHandSide::input`]): stage 0 for t, 1 for t + h/2 (RK4
/// stages 2 and 3 share it), 2 for t + h ([`stage_times`]), each just before the first stage
/// that needs it. The same arithmetic. Computing the inputs there rather than all three up
/// front keeps them from being held across the stages' calls (docs/performance.md, "Measured
/// design decisions"). Written over a [`Lane`]: one run (`f64`) or several side by side.
#[inline(always)]
pub fn rk4_step_inputs<L: Lane, const N: usize, R: RightHandSide<L, N>>(f: &R, x: &[L; N], h: f64) -> [L; N] {
    let k1 = f.rates(&f.input(0), x);
    let middle = f.input(1);
    let k2 = f.rates(&middle, &axpy(x, 0.5 * h, &k1));
    let k3 = f.rates(&middle, &axpy(x, 0.5 * h, &k2));
    let k4 = f.rates(&f.input(2), &axpy(x, h, &k3));
    let mut out = *x;
    let (sixth, two) = (L::splat(h / 6.0), L::splat(2.0));
    for i in 0..N {
        out[i] += sixth * (k1[i] + two * k2[i] + two * k3[i] + k4[i]);
    }
    out
}

#[inline(always)]
fn axpy<L: Lane, const N: usize>(x: &[L; N], a: f64, y: &[L; N]) -> [L; N] {
    let mut out = *x;
    let a = L::splat(a);
    for i in 0..N {
        out[i] += a * y[i];
    }
    out
}
