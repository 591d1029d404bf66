//! The MPC target stored with its hybrid extensions (IV-A).
//!
//! Every hybrid segment of the target is extended past its end by flowing its mode forward
//! with its last input held (the pre-transition state x̂(t⁻) carried beyond the guard), and
//! before its start by flowing its mode backward with its first input held (the
//! post-transition state x̂(t⁺) carried back). All extension states are computed once, so that
//! the cost can read them from any thread. Past its last knot the target is padded with its
//! final state, its final mode and a hold input (for the ball: the hover force mg).

use crate::integrator::{Event, IntegratorSettings};
use crate::solver::extension::{Extensions, ReferenceSource};
use crate::solver::settings::ExtensionRule;
use crate::system::{HybridSystem, Input, State};
use crate::trajectory::Trajectory;

/// A target trajectory with its precomputed hybrid extensions.
#[derive(Clone, Debug)]
pub struct HybridReference<M, const NX: usize, const NU: usize> {
    traj: Trajectory<M, NX, NU>,
    ext: Extensions<M, NX>,
    hold_input: Input<NU>,
}

/// Why a target cannot be used.
#[derive(Clone, Copy, Debug, PartialEq, Eq, thiserror::Error)]
pub enum ReferenceError {
    /// More hybrid segments than `max_segments`.
    #[error("the target has more hybrid segments than max_segments = {max_segments}")]
    TooManySegments {
        /// The limit.
        max_segments: usize,
    },
    /// A state or input of the target is not finite.
    #[error("the target contains non-finite values")]
    NonFinite,
}

impl<M: Copy + PartialEq, const NX: usize, const NU: usize> HybridReference<M, NX, NU> {
    /// Stores `traj` and computes all its extension states with `system` and `integrator`.
    /// `hold_input` is the input of the padding past the target's end.
    pub fn new<S, const NDX: usize>(
        system: &S,
        integrator: &IntegratorSettings,
        traj: Trajectory<M, NX, NU>,
        hold_input: Input<NU>,
        max_segments: usize,
    ) -> Result<Self, ReferenceError>
    where
        S: HybridSystem<NX, NDX, NU, Mode = M>,
    {
        let n = traj.horizon();
        Self::with_extension_window(system, integrator, traj, hold_input, max_segments, n + 1)
    }

    /// Like [`HybridReference::new`], with each extension computed for at most `window` knots
    /// past (before) its transition: what a long target needs when its cost compares with
    /// extensions only within a short time of a transition ([`HybridReference::target`]'s
    /// `max_extension`); beyond the window the segment's end (start) state is held.
    pub fn with_extension_window<S, const NDX: usize>(
        system: &S,
        integrator: &IntegratorSettings,
        traj: Trajectory<M, NX, NU>,
        hold_input: Input<NU>,
        max_segments: usize,
        window: usize,
    ) -> Result<Self, ReferenceError>
    where
        S: HybridSystem<NX, NDX, NU, Mode = M>,
    {
        let finite = traj.xs.iter().all(|x| x.iter().all(|v| v.is_finite())) && traj.us.iter().all(|u| u.iter().all(|v| v.is_finite()));
        if !finite || !hold_input.iter().all(|v| v.is_finite()) {
            return Err(ReferenceError::NonFinite);
        }
        let mut traj = traj;
        traj.recount_transitions();
        let mut ext = Extensions::with_window(max_segments.max(1), traj.horizon(), window);
        if !ext.rebuild(&traj) {
            return Err(ReferenceError::TooManySegments { max_segments });
        }
        let mut data = system.create_data();
        ext.fill(system, &mut data, integrator, &traj);
        Ok(Self { traj, ext, hold_input })
    }

    /// Number of steps of the target (it has `steps() + 1` knots).
    pub fn steps(&self) -> usize {
        self.traj.horizon()
    }
    /// The target trajectory.
    pub fn trajectory(&self) -> &Trajectory<M, NX, NU> {
        &self.traj
    }
    /// The hybrid segments and extension caches.
    pub fn extensions(&self) -> &Extensions<M, NX> {
        &self.ext
    }
    /// The padding input.
    pub fn hold_input(&self) -> Input<NU> {
        self.hold_input
    }
    /// x̂ at knot i (padded past the end).
    pub fn state(&self, i: usize) -> State<NX> {
        self.traj.xs[i.min(self.steps())]
    }
    /// û at knot i (the hold input past the last step).
    pub fn input(&self, i: usize) -> Input<NU> {
        if i < self.steps() {
            self.traj.us[i]
        } else {
            self.hold_input
        }
    }
    /// The target's mode at knot i (padded).
    pub fn mode(&self, i: usize) -> M {
        self.traj.modes[i.min(self.steps())]
    }
    /// The events of step i (none past the end).
    pub fn events(&self, i: usize) -> &[Event<M, NX>] {
        if i < self.steps() {
            &self.traj.events[i]
        } else {
            &[]
        }
    }

    /// The (x̂, û) that a trajectory in `mode` at knot i is compared with. Without the hybrid
    /// update, or when the modes agree, it is knot i itself. With the update and a mismatch, it
    /// is the extension of the target segment of the same mode nearest in time — the forward
    /// extension of an earlier one (the trajectory's transition is late) or the backward
    /// extension of a later one (early) — with that extension's held input. An extension is
    /// used only within `max_extension` seconds of its segment's end (forward) or start
    /// (backward): the update is meant for transition timing errors, not for a mode the
    /// target visits at some distant time (a ball thrown upward at t = 0 is in the target's
    /// post-impact mode, 0.57 s early).
    ///
    /// The third value is the target knot whose weights apply: i itself, or the knot the
    /// extension is anchored at (its held input's knot), so that a comparison in a mode is
    /// weighted like that mode's segment — see [`crate::mpc::TrackingWeights`].
    pub fn target(&self, i: usize, mode: M, hybrid_update: bool, max_extension: f64) -> (State<NX>, Input<NU>, usize) {
        let n = self.steps();
        if i > n || !hybrid_update || mode == self.traj.modes[i] {
            return (self.state(i), self.input(i), i);
        }
        let ti = self.traj.time(i);
        let src = self.ext.source(ExtensionRule::ByMode, &self.traj, i, mode, 0);
        let within = match src {
            ReferenceSource::Forward(j) => ti - self.ext.segments[j].t_end <= max_extension,
            ReferenceSource::Backward(j) => self.ext.segments[j].t_start - ti <= max_extension,
            ReferenceSource::Knot | ReferenceSource::Terminal => false,
        };
        if within {
            let g = self.ext.gain_knot(src, i, n);
            (self.ext.cached_state(&self.traj, src, i), self.traj.us[g], g)
        } else {
            (self.state(i), self.input(i), i)
        }
    }
}
