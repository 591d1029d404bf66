//! The event-driven hybrid integrator (paper eq. 22-24).
//!
//! One call of [`step`] advances the hybrid state over one knot interval [t₀, t₀ + Δ] with the
//! input held:
//! 1. the guards of the current mode are evaluated at the start with the **new** input, so an
//!    input pulse that makes a guard non-positive (a lift-off force) fires an event at the knot;
//! 2. the mode's flow is integrated to the end of the interval ([`rk4`]);
//! 3. every guard that became non-positive is located by bracketing and Illinois root finding
//!    on τ ↦ g(t₀ + τ, φ_τ(x₀), u) ([`root`]), the earliest wins;
//! 4. transversality (ġ < 0) is checked, the reset applied, the event recorded, and the rest of
//!    the interval integrated in the new mode — repeatedly, up to `max_events_per_step`, past
//!    which the step fails with [`IntegrateError::Zeno`].
//!
//! Guards can be missed when one crosses and re-crosses zero inside a single step; choose the
//! step (or `max_step`) so that this cannot happen for the system at hand.

pub mod rk4;
pub mod root;

pub use rk4::{flow_interval, rk4_step, StepMethod};

use crate::system::{HybridSystem, Input, State};

/// Parameters of the event-driven integrator.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct IntegratorSettings {
    /// Flow method: RK4 (default) or the system's exact flow.
    pub method: StepMethod,
    /// Longest RK4 substep [s]; an interval is split into ⌈h / max_step⌉ substeps.
    /// Default ∞: one RK4 step per knot interval (the knot Δ is already small in the paper).
    pub max_step: f64,
    /// Width of the final event-time bracket [s]. Default 1e-12.
    pub event_time_tol: f64,
    /// Root-finder iteration cap per event. Default 100.
    pub max_root_iterations: usize,
    /// More events than this inside one step is reported as Zeno. Default 16.
    pub max_events_per_step: usize,
    /// |ġ| below this at a crossing is a grazing (non-transversal) event. Default 1e-9.
    pub transversality_tol: f64,
    /// A guard within [−guard_tol, 0] at the start of an interval (a state left exactly on a
    /// surface by a reset or a lift-off) fires only if the flow drives it further negative;
    /// this prevents chatter between an impact and a lift-off. Default 1e-9.
    pub guard_tol: f64,
}

impl Default for IntegratorSettings {
    fn default() -> Self {
        Self {
            method: StepMethod::Rk4,
            max_step: f64::INFINITY,
            event_time_tol: 1e-12,
            max_root_iterations: 100,
            max_events_per_step: 16,
            transversality_tol: 1e-9,
            guard_tol: 1e-9,
        }
    }
}

/// One hybrid transition found inside a step.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Event<M, const NX: usize> {
    /// Event time.
    pub t: f64,
    /// Offset of the event from the start of its step, in [0, Δ].
    pub tau: f64,
    /// Pre-event state x(t⁻).
    pub x_minus: State<NX>,
    /// Post-event state x(t⁺) = R(t, x⁻, u).
    pub x_plus: State<NX>,
    /// Mode before the event.
    pub from: M,
    /// Mode after the event.
    pub to: M,
    /// True when the guard was already non-positive at the start of the (sub)interval, i.e.
    /// the event was triggered by the new input rather than by the flow.
    pub at_start: bool,
}

/// Why a step could not be integrated.
#[derive(Clone, Copy, Debug, PartialEq, thiserror::Error)]
pub enum IntegrateError {
    /// More than `max_events_per_step` events in one step.
    #[error("Zeno: more than {max_events} events in the step starting at t = {t0}")]
    Zeno {
        /// Start time of the step.
        t0: f64,
        /// The limit that was exceeded.
        max_events: usize,
    },
    /// A guard was reached tangentially (|ġ| < tolerance): the saltation matrix is undefined.
    #[error("non-transversal event at t = {t}: guard rate {rate:e}")]
    Grazing {
        /// Event time.
        t: f64,
        /// ġ at the event.
        rate: f64,
    },
    /// The flow produced a non-finite state.
    #[error("non-finite state at t = {t}")]
    NonFinite {
        /// Time at which it was detected.
        t: f64,
    },
}

/// Advances (mode, x) from t₀ over `h` with `u` held, appending the step's events to `events`
/// (which is not cleared; reserve `max_events_per_step` once so that this never allocates).
/// Returns the state and mode at t₀ + h.
#[allow(clippy::too_many_arguments)]
pub fn step<S, const NX: usize, const NDX: usize, const NU: usize>(
    sys: &S,
    data: &mut S::Data,
    settings: &IntegratorSettings,
    mode: S::Mode,
    t0: f64,
    x0: &State<NX>,
    u: &Input<NU>,
    h: f64,
    events: &mut Vec<Event<S::Mode, NX>>,
) -> Result<(State<NX>, S::Mode), IntegrateError>
where
    S: HybridSystem<NX, NDX, NU>,
{
    let t_end = t0 + h;
    let mut t = t0;
    let mut x = *x0;
    let mut mode = mode;
    let mut count = 0usize;
    // The transition that led into the current mode at the current instant: its reverse is
    // not taken at that same instant (an impact is never undone by a lift-off at t⁺).
    let mut entered_from: Option<S::Mode> = None;
    loop {
        // 1. Guards already non-positive at the start of the (sub)interval, with this input.
        let mut start_event = None;
        for &to in sys.transitions(mode) {
            if entered_from == Some(to) {
                continue;
            }
            let g = sys.guard(data, mode, to, t, &x, u);
            let fires = g < -settings.guard_tol
                || (g <= 0.0 && {
                    let dg = sys.guard_jacobian(data, mode, to, t, &x, u);
                    dg.dt + dg.dx.dot(&sys.flow(data, mode, t, &x, u)) < -settings.transversality_tol
                });
            if fires {
                start_event = Some(to);
                break;
            }
        }
        if let Some(to) = start_event {
            count += 1;
            if count > settings.max_events_per_step {
                return Err(IntegrateError::Zeno { t0, max_events: settings.max_events_per_step });
            }
            let x_plus = sys.reset(data, mode, to, t, &x, u);
            events.push(Event { t, tau: t - t0, x_minus: x, x_plus, from: mode, to, at_start: true });
            x = x_plus;
            entered_from = Some(mode);
            mode = to;
            continue;
        }
        let remaining = t_end - t;
        if remaining <= 0.0 {
            return Ok((x, mode));
        }
        // 2. Flow to the end of the interval.
        let x_end = flow_interval(sys, data, settings.method, settings.max_step, mode, t, &x, u, remaining, None);
        if !x_end.iter().all(|v| v.is_finite()) {
            return Err(IntegrateError::NonFinite { t: t_end });
        }
        // 3. Earliest crossing among the guards that ended non-positive.
        let mut earliest: Option<(f64, S::Mode)> = None;
        for &to in sys.transitions(mode) {
            let g_end = sys.guard(data, mode, to, t_end, &x_end, u);
            if g_end > 0.0 {
                continue;
            }
            let g_start = sys.guard(data, mode, to, t, &x, u);
            if g_start <= 0.0 && (g_end >= -settings.guard_tol || g_end >= g_start) {
                // Left on (or just past) the surface and not driven further in: not an event.
                continue;
            }
            let (tx, mx) = (t, x);
            let bracket = if g_start > 0.0 {
                root::illinois(
                    |tau| {
                        let xs = flow_interval(sys, data, settings.method, settings.max_step, mode, tx, &mx, u, tau, None);
                        sys.guard(data, mode, to, tx + tau, &xs, u)
                    },
                    0.0,
                    g_start,
                    remaining,
                    g_end,
                    settings.event_time_tol,
                    settings.max_root_iterations,
                )
            } else {
                // On the surface at the start and inside the guard at the end: event at the start.
                root::Bracket { a: 0.0, b: 0.0, fb: g_start, evaluations: 0 }
            };
            if earliest.is_none_or(|(tau, _)| bracket.b < tau) {
                earliest = Some((bracket.b, to));
            }
        }
        let Some((tau, to)) = earliest else {
            return Ok((x_end, mode));
        };
        // 4. Transversality, reset, record, continue in the new mode.
        let x_minus = flow_interval(sys, data, settings.method, settings.max_step, mode, t, &x, u, tau, None);
        let te = t + tau;
        let dg = sys.guard_jacobian(data, mode, to, te, &x_minus, u);
        let rate = dg.dt + dg.dx.dot(&sys.flow(data, mode, te, &x_minus, u));
        if rate.abs() < settings.transversality_tol {
            return Err(IntegrateError::Grazing { t: te, rate });
        }
        count += 1;
        if count > settings.max_events_per_step {
            return Err(IntegrateError::Zeno { t0, max_events: settings.max_events_per_step });
        }
        let x_plus = sys.reset(data, mode, to, te, &x_minus, u);
        events.push(Event { t: te, tau: te - t0, x_minus, x_plus, from: mode, to, at_start: false });
        x = x_plus;
        entered_from = Some(mode);
        mode = to;
        t = te;
    }
}
