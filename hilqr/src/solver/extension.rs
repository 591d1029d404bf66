//! Reference extensions for mode mismatches (paper III-D).
//!
//! The reference is split into hybrid segments j = 0..=M (M events). Segment j runs in one
//! mode from its start (x₀ or the post-event state x⁺ of event j−1) to its end (the pre-event
//! state x⁻ of event j, or x_N). A segment is extended *forward* past its end by flowing its
//! mode with the end knot's input held, and *backward* before its start by flowing its mode
//! backward in time with its first knot's input held. Extension states are computed lazily,
//! one knot at a time, and cached for the whole iteration (the reference does not change
//! during a line search); buffers are sized once.

use super::settings::ExtensionRule;
use crate::integrator::{flow_interval, IntegratorSettings};
use crate::system::{HybridSystem, State};
use crate::trajectory::Trajectory;

/// One hybrid segment of the reference.
#[derive(Clone, Copy, Debug)]
pub struct Segment<M, const NX: usize> {
    /// The segment's mode.
    pub mode: M,
    /// Start time and state (post-event).
    pub t_start: f64,
    /// Post-event state at the start.
    pub x_start: State<NX>,
    /// Step containing the starting event (None for segment 0).
    pub start_step: Option<usize>,
    /// End time (event time, or t_N).
    pub t_end: f64,
    /// Pre-event state at the end (or x_N).
    pub x_end: State<NX>,
    /// Step containing the ending event (None for the last segment).
    pub end_step: Option<usize>,
}

/// Where the forward pass takes its reference from at one knot.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ReferenceSource {
    /// Knot k of the reference itself.
    Knot,
    /// Forward extension of segment j (the candidate lags); gains of the segment's end step.
    Forward(usize),
    /// Backward extension of segment j (the candidate leads); gains of its first full step.
    Backward(usize),
    /// Past the reference's last transition: terminal state and last gains held.
    Terminal,
}

/// Segments of the reference and cached extension states.
#[derive(Clone, Debug)]
pub struct Extensions<M, const NX: usize> {
    /// Segments of the current reference.
    pub segments: Vec<Segment<M, NX>>,
    forward: Vec<Vec<State<NX>>>,
    backward: Vec<Vec<State<NX>>>,
    /// Knots [`Extensions::fill`] computes per extension (a long target needs only the few
    /// knots its cost may compare with, not the whole horizon).
    window: usize,
}

impl<M: Copy + PartialEq, const NX: usize> Extensions<M, NX> {
    /// Sizes the buffers for `max_segments` segments over `n` steps.
    pub fn new(max_segments: usize, n: usize) -> Self {
        Self::with_window(max_segments, n, n + 1)
    }

    /// Like [`Extensions::new`], but [`Extensions::fill`] computes at most `window` knots of each
    /// extension (forward past the segment's end step, backward before its start step); the
    /// buffers are sized for that. For a long MPC target (a 10 s gait has hundreds of segments)
    /// whose cost uses extensions only within a short time of each transition.
    pub fn with_window(max_segments: usize, n: usize, window: usize) -> Self {
        let cap = window.min(n + 1);
        Self {
            segments: Vec::with_capacity(max_segments),
            forward: (0..max_segments).map(|_| Vec::with_capacity(cap)).collect(),
            backward: (0..max_segments).map(|_| Vec::with_capacity(cap)).collect(),
            window: window.max(1),
        }
    }

    /// Rebuilds the segments from a reference and clears the caches. Returns false when the
    /// reference has more segments than the buffers hold (extensions are then disabled).
    pub fn rebuild<const NU: usize>(&mut self, r: &Trajectory<M, NX, NU>) -> bool {
        self.segments.clear();
        let n = r.horizon();
        let cap = self.forward.len();
        let mut cur = Segment { mode: r.modes[0], t_start: r.t0, x_start: r.xs[0], start_step: None, t_end: r.time(n), x_end: r.xs[n], end_step: None };
        for (k, e) in r.all_events() {
            if self.segments.len() + 1 >= cap {
                self.segments.clear();
                return false;
            }
            cur.t_end = e.t;
            cur.x_end = e.x_minus;
            cur.end_step = Some(k);
            self.segments.push(cur);
            cur = Segment { mode: e.to, t_start: e.t, x_start: e.x_plus, start_step: Some(k), t_end: r.time(n), x_end: r.xs[n], end_step: None };
        }
        self.segments.push(cur);
        for v in self.forward.iter_mut().chain(self.backward.iter_mut()) {
            v.clear();
        }
        true
    }

    /// Chooses the reference source at knot k for a candidate in `mode` after `count` events.
    pub fn source<const NU: usize>(&self, rule: ExtensionRule, r: &Trajectory<M, NX, NU>, k: usize, mode: M, count: usize) -> ReferenceSource {
        if self.segments.is_empty() {
            return ReferenceSource::Knot;
        }
        let ref_count = r.transitions_before[k];
        let last = self.segments.len() - 1;
        match rule {
            ExtensionRule::None => ReferenceSource::Knot,
            ExtensionRule::BySegment => {
                if count == ref_count {
                    ReferenceSource::Knot
                } else if count < ref_count {
                    ReferenceSource::Forward(count)
                } else if count <= last {
                    ReferenceSource::Backward(count)
                } else {
                    ReferenceSource::Terminal
                }
            }
            ExtensionRule::ByMode | ExtensionRule::ByModeWithin { .. } => {
                if mode == r.modes[k] {
                    return ReferenceSource::Knot;
                }
                let window = match rule {
                    ExtensionRule::ByModeWithin { window_ms } => window_ms as f64 * 1e-3,
                    _ => f64::INFINITY,
                };
                let tk = r.time(k);
                let prev = (0..ref_count.min(last + 1)).rev().find(|&j| self.segments[j].mode == mode).filter(|&j| tk - self.segments[j].t_end <= window);
                let next = (ref_count + 1..=last).find(|&j| self.segments[j].mode == mode).filter(|&j| self.segments[j].t_start - tk <= window);
                if window.is_finite() && prev.is_none() && next.is_none() {
                    return ReferenceSource::Knot;
                }
                match (prev, next) {
                    (Some(p), Some(q)) => {
                        if tk - self.segments[p].t_end <= self.segments[q].t_start - tk {
                            ReferenceSource::Forward(p)
                        } else {
                            ReferenceSource::Backward(q)
                        }
                    }
                    (Some(p), None) => ReferenceSource::Forward(p),
                    (None, Some(q)) => ReferenceSource::Backward(q),
                    (None, None) => ReferenceSource::Terminal,
                }
            }
        }
    }

    /// The knot whose input and gains are held for a source (and `k` itself for `Knot`).
    pub fn gain_knot(&self, src: ReferenceSource, k: usize, n: usize) -> usize {
        match src {
            ReferenceSource::Knot => k,
            ReferenceSource::Forward(j) => self.segments[j].end_step.unwrap_or(n - 1),
            ReferenceSource::Backward(j) => self.segments[j].start_step.map_or(0, |s| (s + 1).min(n - 1)),
            ReferenceSource::Terminal => n - 1,
        }
    }

    /// Computes every extension state of every segment over the whole horizon (forward
    /// extensions up to knot N, backward ones down to knot 0; at most the window's knots of
    /// each, see [`Extensions::with_window`]), so that [`Extensions::cached_state`] can answer
    /// without `&mut`. Used for a fixed reference that many threads read (the MPC's target, IV-A).
    pub fn fill<S, const NDX: usize, const NU: usize>(&mut self, sys: &S, data: &mut S::Data, integ: &IntegratorSettings, r: &Trajectory<M, NX, NU>)
    where
        S: HybridSystem<NX, NDX, NU, Mode = M>,
    {
        let n = r.horizon();
        let w = self.window;
        for j in 0..self.segments.len() {
            let seg = self.segments[j];
            let last = seg.end_step.map_or(n, |e| n.min(e + w));
            let first = seg.start_step.map_or(0, |s| (s + 1).saturating_sub(w));
            let _ = self.state(sys, data, integ, r, ReferenceSource::Forward(j), last);
            let _ = self.state(sys, data, integ, r, ReferenceSource::Backward(j), first);
        }
    }

    /// The reference state at knot k for a source from the caches only (after
    /// [`Extensions::fill`]); an extension state that was never computed falls back to the
    /// segment's end (forward) or start (backward) state.
    pub fn cached_state<const NU: usize>(&self, r: &Trajectory<M, NX, NU>, src: ReferenceSource, k: usize) -> State<NX> {
        let n = r.horizon();
        match src {
            ReferenceSource::Knot => r.xs[k.min(n)],
            ReferenceSource::Terminal => r.xs[n],
            ReferenceSource::Forward(j) => {
                let seg = &self.segments[j];
                match seg.end_step {
                    None => r.xs[k.min(n)],
                    Some(e) if k <= e => seg.x_end,
                    Some(e) => self.forward[j].get(k - e - 1).copied().unwrap_or(seg.x_end),
                }
            }
            ReferenceSource::Backward(j) => {
                let seg = &self.segments[j];
                match seg.start_step {
                    None => r.xs[k.min(n)],
                    Some(s) if k > s => seg.x_start,
                    Some(s) => self.backward[j].get(s - k).copied().unwrap_or(seg.x_start),
                }
            }
        }
    }

    /// The reference state at knot k for a source, computing and caching extension states.
    pub fn state<S, const NDX: usize, const NU: usize>(
        &mut self,
        sys: &S,
        data: &mut S::Data,
        integ: &IntegratorSettings,
        r: &Trajectory<M, NX, NU>,
        src: ReferenceSource,
        k: usize,
    ) -> State<NX>
    where
        S: HybridSystem<NX, NDX, NU, Mode = M>,
    {
        let n = r.horizon();
        match src {
            ReferenceSource::Knot => r.xs[k],
            ReferenceSource::Terminal => r.xs[n],
            ReferenceSource::Forward(j) => {
                let seg = self.segments[j];
                let Some(e) = seg.end_step else { return r.xs[k] };
                if k <= e {
                    return seg.x_end;
                }
                let u = r.us[e];
                let cache = &mut self.forward[j];
                while cache.len() < k - e {
                    let i = cache.len(); // state at knot e + 1 + i
                    let (t_from, x_from) = if i == 0 { (seg.t_end, seg.x_end) } else { (r.time(e + i), cache[i - 1]) };
                    let t_to = r.time(e + 1 + i);
                    let x = flow_interval(sys, data, integ.method, integ.max_step, seg.mode, t_from, &x_from, &u, t_to - t_from, None);
                    cache.push(x);
                }
                cache[k - e - 1]
            }
            ReferenceSource::Backward(j) => {
                let seg = self.segments[j];
                let Some(s) = seg.start_step else { return r.xs[k] };
                if k > s {
                    return seg.x_start;
                }
                let u = r.us[(s + 1).min(n - 1)];
                let cache = &mut self.backward[j];
                while cache.len() < s - k + 1 {
                    let i = cache.len(); // state at knot s − i
                    let (t_from, x_from) = if i == 0 { (seg.t_start, seg.x_start) } else { (r.time(s - i + 1), cache[i - 1]) };
                    let t_to = r.time(s - i);
                    let x = flow_interval(sys, data, integ.method, integ.max_step, seg.mode, t_from, &x_from, &u, t_to - t_from, None);
                    cache.push(x);
                }
                cache[s - k]
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::systems::{BallMode, BouncingBall};
    use crate::HybridSystem;
    use nalgebra::Vector2;

    /// A 100-knot ball reference with one impact in step 60 (t = 0.605 s).
    fn one_bounce() -> (BouncingBall, Trajectory<BallMode, 2, 1>) {
        let ball = BouncingBall::default();
        let mut r = Trajectory::<BallMode, 2, 1>::new(100, 0.0, 0.01, BallMode::Falling, 4);
        for k in 0..=100 {
            r.modes[k] = if k <= 60 { BallMode::Falling } else { BallMode::Rising };
            r.xs[k] = Vector2::new(1.0, 0.0);
        }
        let x = Vector2::new(0.0, -1.0);
        let data = &mut ball.create_data();
        let x_plus = ball.reset(data, BallMode::Falling, BallMode::Rising, 0.605, &x, &nalgebra::Vector1::zeros());
        r.events[60].push(crate::integrator::Event {
            t: 0.605,
            tau: 0.005,
            x_minus: x,
            x_plus,
            from: BallMode::Falling,
            to: BallMode::Rising,
            at_start: false,
        });
        r.recount_transitions();
        (ball, r)
    }

    #[test]
    fn by_mode_within_a_window_extends_only_near_the_reference_transition() {
        let (_, r) = one_bounce();
        let mut ext = Extensions::new(4, 100);
        assert!(ext.rebuild(&r));
        // A candidate already rising at knot 57 (45 ms early) leads: backward extension of the
        // rising segment, with or without a 50 ms window.
        assert_eq!(ext.source(ExtensionRule::ByMode, &r, 57, BallMode::Rising, 1), ReferenceSource::Backward(1));
        assert_eq!(ext.source(ExtensionRule::ByModeWithin { window_ms: 50 }, &r, 57, BallMode::Rising, 1), ReferenceSource::Backward(1));
        // Rising at knot 20 (0.4 s early): ByMode still extends, the window refuses.
        assert_eq!(ext.source(ExtensionRule::ByMode, &r, 20, BallMode::Rising, 1), ReferenceSource::Backward(1));
        assert_eq!(ext.source(ExtensionRule::ByModeWithin { window_ms: 50 }, &r, 20, BallMode::Rising, 1), ReferenceSource::Knot);
        // Still falling 30 ms after the reference's impact lags: forward extension; 300 ms after: the knot.
        assert_eq!(ext.source(ExtensionRule::ByModeWithin { window_ms: 50 }, &r, 63, BallMode::Falling, 0), ReferenceSource::Forward(0));
        assert_eq!(ext.source(ExtensionRule::ByModeWithin { window_ms: 50 }, &r, 90, BallMode::Falling, 0), ReferenceSource::Knot);
    }

    #[test]
    fn a_windowed_fill_matches_the_full_one_inside_its_window_and_holds_the_boundary_outside() {
        let (ball, r) = one_bounce();
        let integ = IntegratorSettings::default();
        let mut full = Extensions::new(4, 100);
        let mut windowed = Extensions::with_window(4, 100, 5);
        assert!(full.rebuild(&r) && windowed.rebuild(&r));
        full.fill(&ball, &mut ball.create_data(), &integ, &r);
        windowed.fill(&ball, &mut ball.create_data(), &integ, &r);
        // Forward extension of the falling segment (end step 60): knots 61..=65 computed.
        for k in 61..=65 {
            assert_eq!(windowed.cached_state(&r, ReferenceSource::Forward(0), k), full.cached_state(&r, ReferenceSource::Forward(0), k), "knot {k}");
        }
        let end = windowed.segments[0].x_end;
        assert_eq!(windowed.cached_state(&r, ReferenceSource::Forward(0), 80), end);
        assert_ne!(full.cached_state(&r, ReferenceSource::Forward(0), 80), end, "the full fill flows on");
        // Backward extension of the rising segment (start step 60): knots 56..=60 computed.
        for k in 56..=60 {
            assert_eq!(windowed.cached_state(&r, ReferenceSource::Backward(1), k), full.cached_state(&r, ReferenceSource::Backward(1), k), "knot {k}");
        }
        assert_eq!(windowed.cached_state(&r, ReferenceSource::Backward(1), 30), windowed.segments[1].x_start);
    }
}
