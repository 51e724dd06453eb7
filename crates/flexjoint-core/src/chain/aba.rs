//! Forward dynamics by the articulated-body algorithm (Featherstone 2008, Table 7.1;
//! T-eq. 67): q'' = M(q)^-1 (tau - C(q, q') q' - g(q)) in O(n), without forming M. It runs in
//! the folded frames (T-eq. 77, [`super::fold`]), where every joint turns about its local z:
//! S = e_z, U = I^A S is a column of I^A, d = its z entry, and I^a = I^A - U U^T / d passes to
//! the parent without its zero row and column ([`super::articulated`]).

use core::mem::MaybeUninit;

use super::articulated::Reduced;
use super::blocks::{dot, Spatial};
use super::fold::{Frame, JointFrame, SignedFrame};
use super::{Chain, Joints, MAX_JOINTS};
use crate::lane::{isa_dispatch, sin_cos_8, Isa, Lane, Wide};

/// q'' for joint torques `tau` at `(q, dq)` (T-eq. 67): outward, velocities and velocity-product
/// accelerations; inward, each link's articulated inertia and bias force (the link with
/// everything beyond it, as it feels through its joint); outward again, the accelerations.
#[inline]
pub fn aba(chain: &Chain, q: &[f64], dq: &[f64], tau: &[f64]) -> Joints {
    aba_on(chain.isa(), chain, q, dq, tau)
}

isa_dispatch! {
    /// [`aba`] in the instructions of `isa`. The algorithm is scalar, but it is compiled once
    /// for each vector instruction set the processor may have, and the chain's is taken: the
    /// same operations in the same order, so the same bits, in AVX's three-operand encodings
    /// (fewer register copies) and, with AVX-512, with 32 registers instead of 16
    /// (docs/performance.md, "The ABA compiled for the processor").
    #[inline]
    fn aba_on(chain: &Chain, q: &[f64], dq: &[f64], tau: &[f64]) -> Joints;
    // Not inlined: the loop evaluates the ABA at four RK4 stages, and four copies inlined
    // there made one function that took the compiler many minutes, for a call that costs
    // nothing beside the algorithm.
    compiled #[inline(never)];
    // Each compilation takes its sines in its own instructions.
    avx512 => by_frames(Isa::Avx512, chain, q, dq, tau);
    avx2 => by_frames(Isa::Avx2, chain, q, dq, tau);
    portable => by_frames(Isa::Portable, chain, q, dq, tau);
}

/// [`aba_in`] with the chain's kind of frame: [`SignedFrame`] where every O_i is a signed
/// permutation, [`Frame`] otherwise (the same algorithm; products spared where O_i is one).
#[inline(always)]
fn by_frames(isa: Isa, chain: &Chain, q: &[f64], dq: &[f64], tau: &[f64]) -> Joints {
    match chain.signed_origins() {
        Some(origins) => aba_in::<SignedFrame>(isa, chain, origins, q, dq, tau),
        None => aba_in::<Frame>(isa, chain, &[(); MAX_JOINTS], q, dq, tau),
    }
}

/// [`aba`] with the joints' placements as `F`, each made of its folded joint and its entry of
/// `origins`, and the sines in `isa`'s instructions. Inlined only into [`aba_on`]'s three
/// compilations, one per instruction set.
#[inline(always)]
fn aba_in<'c, F: JointFrame<'c>>(isa: Isa, chain: &'c Chain, origins: &'c [F::Origin; MAX_JOINTS], q: &[f64], dq: &[f64], tau: &[f64]) -> Joints {
    let n = chain.n();
    let mut room = [const { MaybeUninit::<Link<F>>::uninit() }; MAX_JOINTS];
    let links = outward(isa, chain, origins, q, dq, &mut room);
    let mut pivots = [Pivot::ZERO; MAX_JOINTS];
    inward(chain, tau, links, &mut pivots[..n]);
    accelerations(chain, links, &pivots[..n])
}

/// What the first outward pass leaves each joint: its frame X_i, c_i and its link's bias force
/// v_i x* I_i v_i (T-eq. 67).
#[derive(Clone, Copy)]
struct Link<F> {
    x: F,
    c: Spatial,
    bias: Spatial,
}

/// What the inward pass leaves each joint for the accelerations: U / d and u / d, with
/// U = I^A e_z, d = U_z and u = tau - p^A_z (T-eq. 67), so that q'' takes no division
/// (T-eq. 80).
#[derive(Clone, Copy)]
struct Pivot {
    /// U / d.
    scaled: Spatial,
    /// u / d: the joint's q'' where X_i a_i-1 + c_i = 0 (T-eq. 80).
    free: f64,
}

impl Pivot {
    const ZERO: Pivot = Pivot { scaled: Spatial::ZERO, free: 0.0 };
}

/// The inward pass (T-eq. 67): each link's articulated inertia I^A and bias force p^A, its own
/// plus what its child passes, carried from the tip to the base (a serial chain: only the
/// child's are needed, none kept).
#[inline(always)]
fn inward<'c, F: JointFrame<'c>>(chain: &Chain, tau: &[f64], links: &[Link<F>], pivots: &mut [Pivot]) {
    let folded = chain.folded();
    let last = links.len() - 1;
    let (mut inertia, mut bias) = (folded[last].blocks, links[last].bias);
    for i in (0..links.len()).rev() {
        // U = I^A e_z, d = S^T U, u = tau - S^T p^A (T-eq. 67).
        let u_column = inertia.column_z();
        let u = tau[i] - bias.angular[2];
        let inverse = 1.0 / u_column.angular[2];
        let scaled = scale(u_column, inverse);
        pivots[i] = Pivot { scaled, free: u * inverse };
        if i > 0 {
            let articulated = Reduced::of(&inertia, u_column, scaled);
            // p^A + I^a c + U u / d, passed to the parent (T-eq. 67).
            let passed = bias.add(articulated.times_xy(links[i].c)).add(scale(scaled, u));
            let (force, moved) = links[i].x.pass_to_parent(passed, &articulated);
            bias = links[i - 1].bias.add(force);
            inertia = folded[i - 1].body.plus(&moved);
        }
    }
}

/// The second outward pass (T-eqs. 67 and 80): q''_i = u_i / d_i - (U_i / d_i)^T (X_i a_i-1 + c_i)
/// and a_i = X_i a_i-1 + c_i + S q''_i; the base accelerates at -g, which puts every link under
/// gravity (as in RNEA). Both factors come from the inward pass, so that the chain of
/// dependences from joint to joint has no division in it.
#[inline(always)]
fn accelerations<'c, F: JointFrame<'c>>(chain: &Chain, links: &[Link<F>], pivots: &[Pivot]) -> Joints {
    let mut ddq = [0.0; MAX_JOINTS];
    let mut a = Spatial { angular: [0.0; 3], linear: [-chain.gravity.x, -chain.gravity.y, -chain.gravity.z] };
    for (i, (link, pivot)) in links.iter().zip(pivots).enumerate() {
        a = link.x.motion_to_child(a).add(link.c);
        ddq[i] = pivot.free - dot(pivot.scaled.angular, a.angular) - dot(pivot.scaled.linear, a.linear);
        a.angular[2] += ddq[i];
    }
    ddq
}

/// k s.
#[inline(always)]
fn scale(s: Spatial, k: f64) -> Spatial {
    let (w, v) = (s.angular, s.linear);
    Spatial { angular: [w[0] * k, w[1] * k, w[2] * k], linear: [v[0] * k, v[1] * k, v[2] * k] }
}

/// The outward pass (T-eq. 67): each joint's folded frame X_i at q_i (T-eq. 77),
/// v_i = X_i v_i-1 + e_z q'_i, c_i = v_i x e_z q'_i, and each link's bias force v_i x* I_i v_i,
/// the start of its articulated bias (its inertia's start is the link's own,
/// [`Folded::blocks`](super::fold::Folded)). The sines and cosines of all joints come at once,
/// as the lanes of one vector in the chain's registers ([`sin_cos_8`]: the crate's sine, the
/// same bits as one at a time).
///
/// The links are written into `room`, which is not filled first. A fill with a constant (the
/// signed path's links hold a reference, so not all zero bits) was eight calls of `memcpy` per
/// evaluation; an array built by value (`array::from_fn`) was one copy of all of it
/// (docs/performance.md).
#[inline(always)]
fn outward<'c, 'r, F: JointFrame<'c>>(
    isa: Isa,
    chain: &'c Chain,
    origins: &'c [F::Origin; MAX_JOINTS],
    q: &[f64],
    dq: &[f64],
    room: &'r mut [MaybeUninit<Link<F>>; MAX_JOINTS],
) -> &'r [Link<F>] {
    let n = chain.n().min(MAX_JOINTS);
    let angles = Wide(core::array::from_fn(|i| if i < n { q[i] } else { 0.0 }));
    let (sin, cos) = sin_cos_8(isa, angles);
    let (folded, dq) = (chain.folded(), &dq[..n]);
    let mut v = Spatial::ZERO;
    // Indexed (i < n <= MAX_JOINTS: no bounds checks). The zip of the three arrays with
    // `enumerate` and `take` took about 15 instructions of loop control per joint (cachegrind's
    // lines of `zip` and `take`; docs/performance.md).
    for i in 0..n {
        let x = F::at(&folded[i], &origins[i], sin.lane(i), cos.lane(i));
        v = x.motion_to_child(v);
        v.angular[2] += dq[i];
        room[i].write(Link { x, c: v.cross_z(dq[i]), bias: v.cross_force(folded[i].body.times(v)) });
    }
    // SAFETY: the loop above wrote the first n entries (n <= MAX_JOINTS), and a
    // `MaybeUninit<Link<F>>` has the layout of a `Link<F>`.
    unsafe { core::slice::from_raw_parts(room.as_ptr().cast::<Link<F>>(), n) }
}

#[cfg(all(test, feature = "std"))]
mod tests {
    use super::*;
    use crate::chain::fold::Along;
    use crate::chain::JointSpec;

    /// A joint of a seven-joint arm, from `k`: every field different from joint to joint. With
    /// `right_angled`, its frame is turned by multiples of 90 degrees and its axis is a signed
    /// coordinate axis (the signed path); otherwise by any angles, about any axis.
    fn joint(k: usize, right_angled: bool) -> JointSpec {
        let x = |j: usize| ((k * 7 + j) as f64 * 0.37).sin();
        let (origin_rpy, axis) = if right_angled {
            let quarter = |j: usize| core::f64::consts::FRAC_PI_2 * ((k + j) % 4) as f64;
            // Joints 2, 5 and 6 turn about signed coordinate axes and are turned about x and y;
            // the others turn about z and are turned about x, so that their O_i are among
            // fold::KNOWN where their parents turn about z too.
            let mut axis = [0.0; 3];
            if k % 3 == 2 || k == 6 {
                axis[k % 3] = if k.is_multiple_of(2) { 1.0 } else { -1.0 };
                ([quarter(0), quarter(1), 0.0], axis)
            } else {
                axis[2] = 1.0;
                ([quarter(0), 0.0, 0.0], axis)
            }
        } else {
            ([x(0) * 3.0, x(1) * 3.0, x(2) * 3.0], [x(3), x(4), 0.5 + x(5)])
        };
        // The right-angled chain's joints at the origin, along each axis, or anywhere
        // (fold::Along).
        let origin_xyz = match (right_angled, k % 5) {
            (true, 0) => [0.0; 3],
            (true, 1) => [0.3 * x(6), 0.0, 0.0],
            (true, 2) => [0.0, 0.3 * x(7), 0.0],
            (true, 3) => [0.0, 0.0, 0.4],
            _ => [0.3 * x(6), 0.3 * x(7), 0.4],
        };
        JointSpec {
            origin_xyz,
            origin_rpy,
            axis,
            mass: 2.0 + x(8),
            com: [0.1 * x(9), 0.1 * x(10), 0.1],
            inertia: [0.3, 0.4, 0.5, 0.02 * x(11), 0.02 * x(12), 0.02 * x(13)],
        }
    }

    /// Each instruction set's path gives the portable path's q'', bit for bit: the same
    /// operations in the same order, on the signed and the general frames, for every n.
    #[test]
    fn every_instruction_sets_path_gives_the_portable_bits() {
        // An `Isa` only after the check that lets it exist.
        let mut paths: Vec<Isa> = Vec::new();
        #[cfg(target_arch = "x86_64")]
        {
            if std::is_x86_feature_detected!("avx512f") {
                paths.push(Isa::Avx512);
            }
            if std::is_x86_feature_detected!("avx2") {
                paths.push(Isa::Avx2);
            }
        }
        for right_angled in [true, false] {
            for n in 1..=MAX_JOINTS {
                let joints: Vec<JointSpec> = (0..n).map(|k| joint(k, right_angled)).collect();
                let chain = Chain::new(&joints, [0.0, 0.0, -9.81]).expect("a valid chain");
                assert_eq!(chain.signed(), right_angled, "n = {n}");
                let state = |j: usize| -> Joints { core::array::from_fn(|i| ((i * 3 + j) as f64 * 1.3).sin() * 2.0) };
                let (q, dq, tau) = (state(0), state(1), state(2));
                let ours = aba_on(Isa::Portable, &chain, &q, &dq, &tau);
                assert!(ours[..n].iter().all(|x| x.is_finite()));
                // Entries past n are not read: the plant passes every lane of its vectors.
                let first_n = |x: Joints| -> Joints { core::array::from_fn(|i| if i < n { x[i] } else { 0.0 }) };
                let padded_with_zeros = aba_on(Isa::Portable, &chain, &first_n(q), &first_n(dq), &first_n(tau));
                assert_eq!(ours.map(f64::to_bits), padded_with_zeros.map(f64::to_bits), "n = {n}");
                for &isa in &paths {
                    let theirs = aba_on(isa, &chain, &q, &dq, &tau);
                    assert_eq!(ours.map(f64::to_bits), theirs.map(f64::to_bits), "{isa:?}, n = {n}, signed {right_angled}");
                }
                // The known permutations (fold::Known) give the bits of their data.
                let mut by_data = chain;
                if let Some(origins) = by_data.signed_origins.as_mut() {
                    let kinds: Vec<Option<usize>> = origins[..n].iter().map(|o| o.known).collect();
                    if n == MAX_JOINTS {
                        assert!([Some(0), Some(1), Some(2), None].iter().all(|k| kinds.contains(k)), "{kinds:?}");
                    }
                    origins.iter_mut().for_each(|o| o.known = None);
                }
                let theirs = aba_on(Isa::Portable, &by_data, &q, &dq, &tau);
                assert_eq!(ours.map(f64::to_bits), theirs.map(f64::to_bits), "by data, n = {n}, signed {right_angled}");
                // Translations along an axis (fold::Along) give the general one's values.
                if right_angled && n == MAX_JOINTS {
                    let along: Vec<Along> = chain.folded()[..n].iter().map(|f| f.along).collect();
                    assert!(along.contains(&Along::Origin) && along.contains(&Along::Anywhere), "{along:?}");
                    assert!((0..3).all(|axis| along.contains(&Along::Axis(axis))), "{along:?}");
                }
                let mut anywhere = chain;
                anywhere.folded.iter_mut().for_each(|f| f.along = Along::Anywhere);
                assert_eq!(ours, aba_on(Isa::Portable, &anywhere, &q, &dq, &tau), "anywhere, n = {n}, signed {right_angled}");
            }
        }
    }
}
