//! A hybrid trajectory over N knots: states, inputs, the mode at every knot and the events
//! inside every step. Buffers are sized once ([`Trajectory::new`]) and overwritten in place.

use crate::integrator::Event;
use crate::system::{Input, State};

/// A hybrid trajectory of N steps (N + 1 knots).
#[derive(Clone, Debug)]
pub struct Trajectory<M, const NX: usize, const NU: usize> {
    /// Start time t₀.
    pub t0: f64,
    /// Knot interval Δ.
    pub dt: f64,
    /// x_k, k = 0..=N.
    pub xs: Vec<State<NX>>,
    /// u_k, k = 0..N.
    pub us: Vec<Input<NU>>,
    /// Mode at t_k (before any event of step k), k = 0..=N.
    pub modes: Vec<M>,
    /// Number of events strictly before t_k (in steps 0..k), k = 0..=N.
    pub transitions_before: Vec<usize>,
    /// Events inside step k, in time order (capacity reserved once).
    pub events: Vec<Vec<Event<M, NX>>>,
    /// Total cost J of the trajectory.
    pub cost: f64,
    /// What a rollout with substeps really did inside each step: the state at the start of
    /// substep j of step k, its mode and the input the policy gave there, at index k·m + j
    /// (m = [`SubstepTrace::substeps`]). Empty unless the engine records it.
    pub trace: SubstepTrace<M, NX, NU>,
}

/// The substep states and inputs of a rollout (see [`Trajectory::trace`]). A policy that
/// follows this trajectory compares against these states and starts from these inputs at
/// every substep, so that its α = 0 rollout reproduces the trajectory exactly, where
/// interpolating between knots would not.
#[derive(Clone, Debug)]
pub struct SubstepTrace<M, const NX: usize, const NU: usize> {
    /// Substeps per step m (0: no trace).
    pub substeps: usize,
    /// State at the start of each substep, N·m entries.
    pub xs: Vec<State<NX>>,
    /// Mode in which the policy was evaluated at each substep (after the events of the step
    /// before it), N·m entries.
    pub modes: Vec<M>,
    /// Input of each substep, N·m entries: what the plant applied there where the engine knows
    /// it (a motor model's PD and limits included), otherwise the policy's input.
    pub us: Vec<Input<NU>>,
}

impl<M, const NX: usize, const NU: usize> Default for SubstepTrace<M, NX, NU> {
    fn default() -> Self {
        Self { substeps: 0, xs: Vec::new(), modes: Vec::new(), us: Vec::new() }
    }
}

impl<M: Copy + PartialEq, const NX: usize, const NU: usize> SubstepTrace<M, NX, NU> {
    /// The trace of step k, substep j, if it was recorded for a step starting at `x_k`
    /// (a trajectory edited after its rollout — shifted, refilled from a target — has
    /// knots the trace no longer matches, which then fall back to the knot data), and if the
    /// trajectory was in `mode` there: a rollout in another mode follows an extension.
    pub fn at(&self, k: usize, j: usize, x_k: &State<NX>, mode: M) -> Option<(&State<NX>, &Input<NU>)> {
        let m = self.substeps;
        if m == 0 || j >= m || (k + 1) * m > self.xs.len() || self.xs[k * m] != *x_k || self.modes[k * m + j] != mode {
            return None;
        }
        Some((&self.xs[k * m + j], &self.us[k * m + j]))
    }

    /// The recorded state at the start of substep j of step k, if j is inside the step and the
    /// step was recorded (no mode or knot check: the caller has matched step k with [`Self::at`]).
    pub fn state(&self, k: usize, j: usize) -> Option<&State<NX>> {
        let m = self.substeps;
        (j < m && (k + 1) * m <= self.xs.len()).then(|| &self.xs[k * m + j])
    }
}

impl<M: Copy, const NX: usize, const NU: usize> Trajectory<M, NX, NU> {
    /// Allocates a trajectory of `n` steps whose per-step event lists hold `max_events` events.
    pub fn new(n: usize, t0: f64, dt: f64, mode: M, max_events: usize) -> Self {
        Self {
            t0,
            dt,
            xs: vec![State::zeros(); n + 1],
            us: vec![Input::zeros(); n],
            modes: vec![mode; n + 1],
            transitions_before: vec![0; n + 1],
            events: (0..n).map(|_| Vec::with_capacity(max_events)).collect(),
            cost: f64::INFINITY,
            trace: SubstepTrace::default(),
        }
    }
    /// Sizes the substep trace for `substeps` substeps per step (0 or 1: no trace). Done once,
    /// when a rollout buffer is allocated.
    pub fn reserve_trace(&mut self, substeps: usize) {
        let len = if substeps > 1 { self.horizon() * substeps } else { 0 };
        let mode = self.modes[0];
        self.trace = SubstepTrace {
            substeps: if substeps > 1 { substeps } else { 0 },
            xs: vec![State::zeros(); len],
            modes: vec![mode; len],
            us: vec![Input::zeros(); len],
        };
    }
    /// Number of steps N.
    pub fn horizon(&self) -> usize {
        self.us.len()
    }
    /// Makes `self` a copy of `other`; allocates nothing when both have the same shape
    /// (horizon, event capacity, substep trace), as the buffers of one solver do.
    pub fn copy_from(&mut self, other: &Self) {
        self.t0 = other.t0;
        self.dt = other.dt;
        self.cost = other.cost;
        copy_vec(&mut self.xs, &other.xs);
        copy_vec(&mut self.us, &other.us);
        copy_vec(&mut self.modes, &other.modes);
        copy_vec(&mut self.transitions_before, &other.transitions_before);
        copy_nested(&mut self.events, &other.events);
        self.trace.substeps = other.trace.substeps;
        copy_vec(&mut self.trace.xs, &other.trace.xs);
        copy_vec(&mut self.trace.modes, &other.trace.modes);
        copy_vec(&mut self.trace.us, &other.trace.us);
    }
    /// t_k.
    pub fn time(&self, k: usize) -> f64 {
        self.t0 + k as f64 * self.dt
    }
    /// Total number of events.
    pub fn transition_count(&self) -> usize {
        self.transitions_before[self.horizon()]
    }
    /// Iterates over all events with the index of the step that contains them.
    pub fn all_events(&self) -> impl Iterator<Item = (usize, &Event<M, NX>)> {
        self.events.iter().enumerate().flat_map(|(k, ev)| ev.iter().map(move |e| (k, e)))
    }
    /// Recomputes `transitions_before` from the per-step event lists.
    pub fn recount_transitions(&mut self) {
        let mut count = 0;
        for k in 0..self.horizon() {
            self.transitions_before[k] = count;
            count += self.events[k].len();
        }
        let n = self.horizon();
        self.transitions_before[n] = count;
    }

    /// Receding-horizon shift by `k` knots (Crocoddyl's `circularAppend`): knot j takes the
    /// data of knot j + k, t₀ advances by k·Δ, the buffers are rotated in place (no
    /// allocation). The `k` freed tail knots hold the last valid knot (state, mode, input),
    /// with no events; callers usually overwrite them. `k ≥ N` keeps only the final knot.
    pub fn shift(&mut self, k: usize) {
        let n = self.horizon();
        let k = k.min(n);
        if k == 0 {
            return;
        }
        self.xs.rotate_left(k);
        self.modes.rotate_left(k);
        self.us.rotate_left(k);
        self.events.rotate_left(k);
        let (x_last, m_last) = (self.xs[n - k], self.modes[n - k]);
        for j in n - k + 1..=n {
            self.xs[j] = x_last;
            self.modes[j] = m_last;
        }
        let u_last = if n > k { self.us[n - k - 1] } else { self.us[n - 1] };
        for j in n - k..n {
            self.us[j] = u_last;
            self.events[j].clear();
        }
        // The substep trace is not shifted: a policy that follows the shifted trajectory (a warm
        // start's α = 0, a lead's prediction) finds no trace entry starting at its knots' states
        // and falls back to the knot data, interpolated as the tracker follows a published plan,
        // rather than replaying the solver's own substeps. Shifting the trace too (ff1c67d) made
        // that rollout reproduce the old plan exactly, and HiLQR MPC's lock-step Table II went
        // from 15 to 12 of 16 (planner/README.md, "Warm starts").
        self.t0 += k as f64 * self.dt;
        self.recount_transitions();
        self.cost = f64::INFINITY;
    }

    /// The mode sequence (mode of every hybrid segment), e.g. [Falling, Rising, Falling].
    pub fn mode_sequence(&self) -> Vec<M> {
        let mut seq = vec![self.modes[0]];
        seq.extend(self.all_events().map(|(_, e)| e.to));
        seq
    }
}

/// `dst = src`, reusing `dst`'s capacity.
pub(crate) fn copy_vec<T: Copy>(dst: &mut Vec<T>, src: &[T]) {
    dst.clear();
    dst.extend_from_slice(src);
}

/// `dst = src` for a list of lists, reusing every inner list's capacity.
pub(crate) fn copy_nested<T: Copy>(dst: &mut Vec<Vec<T>>, src: &[Vec<T>]) {
    dst.truncate(src.len());
    for (d, s) in dst.iter_mut().zip(src) {
        copy_vec(d, s);
    }
    for s in &src[dst.len()..] {
        dst.push(s.clone());
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_shift_leaves_no_substep_of_the_trace_to_replay() {
        let (n, m) = (4, 3);
        let mut t: Trajectory<u8, 1, 1> = Trajectory::new(n, 0.0, 0.1, 0, 1);
        t.reserve_trace(m);
        for k in 0..=n {
            t.xs[k] = State::<1>::new(k as f64);
        }
        for i in 0..n * m {
            t.trace.xs[i] = State::<1>::new((i / m) as f64 + (i % m) as f64 / 10.0);
        }
        assert!(t.trace.at(1, 2, &t.xs[1], 0).is_some(), "before the shift the trace matches its knots");
        t.shift(1);
        // The knots moved and the trace did not: no knot's state starts its old trace entry (a
        // knot state that repeated exactly, as on a perfectly still stand, would still match
        // one, whose substeps are then that same still state).
        for k in 0..n {
            for j in 0..m {
                assert!(t.trace.at(k, j, &t.xs[k], 0).is_none(), "knot {k}, substep {j}");
            }
        }
    }
}
