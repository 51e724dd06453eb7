//! Discrete single-input single-output LTI filters in state space, used by the DOB.
//!
//! Design (once, at construction): a continuous realisation is discretised by zero-order hold,
//! `Ad = e^{A Ts}`, `Bd = int_0^Ts e^{A s} ds B` (T-eq. 10), from one matrix exponential of the
//! augmented matrix `[[A, B], [0, 0]] Ts`. The DC gain is then renormalised to exactly its
//! continuous value (1 for both DOB filters), so rounding in the exponential cannot leave a
//! steady-state bias in the disturbance estimate. Run time: `y = C x + D u`, `x <- Ad x + Bd u`,
//! in fixed-size arrays.

use crate::error::ConfigError;
use crate::lane::Lane;
use nalgebra::SMatrix;

/// Highest filter order supported (states per filter).
pub const MAX_ORDER: usize = 7;
const AUG: usize = MAX_ORDER + 1;
type Square = SMatrix<f64, MAX_ORDER, MAX_ORDER>;
type Augmented = SMatrix<f64, AUG, AUG>;

/// A continuous-time realisation `x' = A x + B u, y = C x + D u` of order `n <= MAX_ORDER`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Continuous {
    pub a: [[f64; MAX_ORDER]; MAX_ORDER],
    pub b: [f64; MAX_ORDER],
    pub c: [f64; MAX_ORDER],
    pub d: f64,
    pub n: usize,
}

impl Continuous {
    /// `order` first-order lags `w/(s + w)` in series: Q(s) = w^m/(s + w)^m (eq. 9, erratum E1).
    pub fn lag_chain(order: usize, w: f64) -> Continuous {
        let mut sys = Continuous { a: [[0.0; MAX_ORDER]; MAX_ORDER], b: [0.0; MAX_ORDER], c: [0.0; MAX_ORDER], d: 0.0, n: order };
        for i in 0..order {
            sys.a[i][i] = -w;
            if i > 0 {
                sys.a[i][i - 1] = w;
            }
        }
        if order > 0 {
            sys.b[0] = w;
            sys.c[order - 1] = 1.0;
        } else {
            sys.d = 1.0;
        }
        sys
    }

    /// Biproper second-order section `(b2 s^2 + b1 s + b0)/(s^2 + a1 s + a0)` in controllable
    /// canonical form.
    pub fn biquad(b2: f64, b1: f64, b0: f64, a1: f64, a0: f64) -> Continuous {
        let mut sys = Continuous { a: [[0.0; MAX_ORDER]; MAX_ORDER], b: [0.0; MAX_ORDER], c: [0.0; MAX_ORDER], d: b2, n: 2 };
        sys.a[0][1] = 1.0;
        sys.a[1][0] = -a0;
        sys.a[1][1] = -a1;
        sys.b[1] = 1.0;
        sys.c[0] = b0 - b2 * a0;
        sys.c[1] = b1 - b2 * a1;
        sys
    }

    /// Series connection: `self` first, then `next` (y = next(self(u))).
    pub fn then(&self, next: &Continuous) -> Result<Continuous, ConfigError> {
        let n = self.n + next.n;
        if n > MAX_ORDER {
            return Err(ConfigError { field: "controller.dob.order", value: n as f64, allowed: "a filter order of at most 7" });
        }
        let mut sys = Continuous { a: [[0.0; MAX_ORDER]; MAX_ORDER], b: [0.0; MAX_ORDER], c: [0.0; MAX_ORDER], d: next.d * self.d, n };
        let o = self.n;
        for i in 0..self.n {
            for j in 0..self.n {
                sys.a[i][j] = self.a[i][j];
            }
            sys.b[i] = self.b[i];
            sys.c[i] = next.d * self.c[i];
        }
        for i in 0..next.n {
            for j in 0..next.n {
                sys.a[o + i][o + j] = next.a[i][j];
            }
            for j in 0..self.n {
                sys.a[o + i][j] = next.b[i] * self.c[j];
            }
            sys.b[o + i] = next.b[i] * self.d;
            sys.c[o + i] = next.c[i];
        }
        Ok(sys)
    }

    /// DC gain `D - C A^-1 B` (A must be Hurwitz; true of every DOB filter).
    pub fn dc_gain(&self) -> f64 {
        let a = padded(&self.a, self.n, 1.0);
        let b = column(&self.b);
        match a.lu().solve(&b) {
            Some(x) => self.d - (0..self.n).map(|i| self.c[i] * x[i]).sum::<f64>(),
            None => f64::NAN,
        }
    }
}

/// A discretised filter: coefficients only (its state is a [`FilterState`]); `L` = f64 for
/// one run, a [`Lane`] of runs side by side (filters of one order).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Discrete<L = f64> {
    pub a: [[L; MAX_ORDER]; MAX_ORDER],
    pub b: [L; MAX_ORDER],
    pub c: [L; MAX_ORDER],
    pub d: L,
    pub n: usize,
    /// Steady state per unit constant input, `(I - Ad)^-1 Bd`, for starting at rest.
    x_rest: [L; MAX_ORDER],
}

/// The state of one discrete filter.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FilterState<L = f64> {
    pub x: [L; MAX_ORDER],
}

impl<L: Lane> Default for FilterState<L> {
    fn default() -> Self {
        FilterState { x: [L::splat(0.0); MAX_ORDER] }
    }
}

impl Discrete {
    /// Zero-order-hold discretisation of `sys` at period `ts`, DC gain renormalised to
    /// `sys.dc_gain()`.
    pub fn zoh(sys: &Continuous, ts: f64) -> Discrete {
        let n = sys.n;
        let mut aug = Augmented::zeros();
        for i in 0..n {
            for j in 0..n {
                aug[(i, j)] = sys.a[i][j] * ts;
            }
            aug[(i, n)] = sys.b[i] * ts;
        }
        let e = expm(&aug);
        let mut out = Discrete { a: [[0.0; MAX_ORDER]; MAX_ORDER], b: [0.0; MAX_ORDER], c: sys.c, d: sys.d, n, x_rest: [0.0; MAX_ORDER] };
        for i in 0..n {
            for j in 0..n {
                out.a[i][j] = e[(i, j)];
            }
            out.b[i] = e[(i, n)];
        }
        out.x_rest = out.rest_state_per_unit();
        let scale = sys.dc_gain() / out.dc_gain();
        if scale.is_finite() {
            for i in 0..n {
                out.b[i] *= scale;
                out.x_rest[i] *= scale;
            }
            out.d *= scale;
        }
        out
    }

    fn rest_state_per_unit(&self) -> [f64; MAX_ORDER] {
        let i_minus_a = Square::identity() - padded(&self.a, self.n, 0.0);
        let mut x = [0.0; MAX_ORDER];
        if let Some(sol) = i_minus_a.lu().solve(&column(&self.b)) {
            for i in 0..self.n {
                x[i] = sol[i];
            }
        }
        x
    }

    /// DC gain `C (I - Ad)^-1 Bd + D`.
    pub fn dc_gain(&self) -> f64 {
        self.d + (0..self.n).map(|i| self.c[i] * self.x_rest[i]).sum::<f64>()
    }

}

impl<L: Lane> Discrete<L> {
    /// The filters `lane(0)`, `lane(1)`, ... (all of one order) side by side.
    pub fn stack<'a>(lane: impl Fn(usize) -> &'a Discrete + Copy) -> Self {
        let of = |f: &dyn Fn(&Discrete) -> f64| L::from_fn(|i| f(lane(i)));
        Discrete {
            a: core::array::from_fn(|r| core::array::from_fn(|c| of(&|d| d.a[r][c]))),
            b: core::array::from_fn(|r| of(&|d| d.b[r])),
            c: core::array::from_fn(|r| of(&|d| d.c[r])),
            d: of(&|d| d.d),
            n: lane(0).n,
            x_rest: core::array::from_fn(|r| of(&|d| d.x_rest[r])),
        }
    }

    /// The state the filter has after a constant input `u` for ever.
    pub fn rest(&self, u: L) -> FilterState<L> {
        let mut state = FilterState::default();
        for i in 0..self.n {
            state.x[i] = self.x_rest[i] * u;
        }
        state
    }

    /// Output `C x + D u` for the current state and input `u` (no state change).
    pub fn output(&self, state: &FilterState<L>, u: L) -> L {
        let mut y = self.d * u;
        for i in 0..self.n {
            y += self.c[i] * state.x[i];
        }
        y
    }

    /// Advances the state by one period with input `u`: `x <- Ad x + Bd u`.
    pub fn advance(&self, state: &mut FilterState<L>, u: L) {
        let mut next = [L::splat(0.0); MAX_ORDER];
        for (i, value) in next[..self.n].iter_mut().enumerate() {
            let mut acc = self.b[i] * u;
            for j in 0..self.n {
                acc += self.a[i][j] * state.x[j];
            }
            *value = acc;
        }
        state.x[..self.n].copy_from_slice(&next[..self.n]);
    }

    /// Corrects the last [`Discrete::advance`] for an input that was `du` larger than the one
    /// given: `x <- x + Bd du`, since the advance is linear in its input. Inlined for the DOB's
    /// conditioning ([`crate::control::dob::Dob::condition`]).
    #[inline(always)]
    pub fn correct_input(&self, state: &mut FilterState<L>, du: L) {
        for i in 0..self.n {
            state.x[i] += self.b[i] * du;
        }
    }

    /// [`Discrete::output`] for a filter of order `N` (`N == self.n`), for the per-step path (the
    /// DOB dispatches on its order once per period): the order as a constant, so the loops
    /// unroll; the operations and their order are those of [`Discrete::output`].
    #[inline(always)]
    pub fn output_n<const N: usize>(&self, state: &FilterState<L>, u: L) -> L {
        let mut y = self.d * u;
        for i in 0..N {
            y += self.c[i] * state.x[i];
        }
        y
    }

    /// [`Discrete::advance`] for a filter of order `N` (`N == self.n`).
    #[inline(always)]
    pub fn advance_n<const N: usize>(&self, state: &mut FilterState<L>, u: L) {
        let mut next = [L::splat(0.0); N];
        for (i, value) in next.iter_mut().enumerate() {
            let mut acc = self.b[i] * u;
            for j in 0..N {
                acc += self.a[i][j] * state.x[j];
            }
            *value = acc;
        }
        state.x[..N].copy_from_slice(&next);
    }
}

fn padded(a: &[[f64; MAX_ORDER]; MAX_ORDER], n: usize, diagonal_fill: f64) -> Square {
    let mut m = Square::zeros();
    for i in 0..MAX_ORDER {
        for j in 0..MAX_ORDER {
            m[(i, j)] = if i < n && j < n { a[i][j] } else if i == j { diagonal_fill } else { 0.0 };
        }
    }
    m
}

fn column(v: &[f64; MAX_ORDER]) -> SMatrix<f64, MAX_ORDER, 1> {
    SMatrix::<f64, MAX_ORDER, 1>::from_column_slice(v)
}

/// Matrix exponential, the same in the std and no_std builds (nalgebra's Padé `exp` needs std,
/// and gave other last bits, so the two builds designed different filters): scaling and
/// squaring with a Taylor series of 20 terms on the scaled matrix (norm <= 1/2), accurate to
/// rounding.
fn expm(m: &Augmented) -> Augmented {
    let norm = m.abs().row_sum().max();
    let mut squarings = 0;
    let mut scale = 1.0;
    while norm * scale > 0.5 {
        scale *= 0.5;
        squarings += 1;
    }
    let a = m * scale;
    let mut term = Augmented::identity();
    let mut sum = Augmented::identity();
    for i in 1..=20 {
        term = term * a / i as f64;
        sum += term;
    }
    for _ in 0..squarings {
        sum = sum * sum;
    }
    sum
}
