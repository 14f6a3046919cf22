//! The planar overhead crane of the paper's §3.1: a trolley of mass `M` on a bridge, a point
//! payload of mass `m` on a rigid rope of length `l`, driven by a force `u` held constant
//! over each sample, with the nonlinear friction of eq. 9.
//!
//! Equations of motion (paper eqs. 7–8), generalised coordinates `q = [x, α]`:
//!
//! ```text
//! (M + m) ẍ + m l α̈ cos α − m l α̇² sin α = F                      (7)
//! m l² α̈ + m l ẍ cos α + m g l sin α = 0                           (8)
//! F = u − F_fr,   F_fr = f0 tanh(ẋ / ξ) + kp ẋ + kr |ẋ| ẋ            (9)
//! ```
//!
//! Friction opposes the motion, so the generalised force on `x` is `u − F_fr`. Solving the
//! two equations for the accelerations (determinant `m l² (M + m sin²α)`):
//!
//! ```text
//! ẍ = (F + m l α̇² sin α + m g sin α cos α) / (M + m sin²α)
//! α̈ = −((M + m) g sin α + cos α (F + m l α̇² sin α)) / (l (M + m sin²α))
//! ```

use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};
use crate::integrate::{self, Stats, Tolerance, Vector};
use crate::run::Run;

/// Physical parameters of the crane (paper Table 1).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct CraneParams {
    /// Trolley mass `M` in kg (Table 1: 500).
    pub trolley_mass: f64,
    /// Payload mass `m` in kg (Table 1: 10–50).
    pub payload_mass: f64,
    /// Rope length `l` in m (Table 1: 0.5–3).
    pub rope_length: f64,
    /// Coulomb friction level `f_fr0` in N (Table 1: 4.4).
    pub coulomb: f64,
    /// Smoothing speed `ξ` of the Coulomb term in m/s (Table 1's ζ = 0.01, see NOTES.md).
    pub xi: f64,
    /// Viscous coefficient `kp` in N·s/m (Table 1: 0.05).
    pub viscous: f64,
    /// Quadratic coefficient `kr` in N·s²/m² (Table 1: 0.45).
    pub quadratic: f64,
    /// Gravitational acceleration `g` in m/s² (9.81).
    pub g: f64,
}

impl CraneParams {
    /// Table 1's crane with payload mass `m` (kg) and rope length `l` (m).
    ///
    /// ```
    /// let p = crane_model::CraneParams::table1(0.9, 10.0);
    /// assert_eq!(p.trolley_mass, 500.0);
    /// ```
    pub fn table1(l: f64, m: f64) -> Self {
        Self {
            trolley_mass: 500.0,
            payload_mass: m,
            rope_length: l,
            coulomb: 4.4,
            xi: 0.01,
            viscous: 0.05,
            quadratic: 0.45,
            g: 9.81,
        }
    }

    /// The same crane without any friction (for conservation checks).
    pub fn frictionless(self) -> Self {
        Self {
            coulomb: 0.0,
            viscous: 0.0,
            quadratic: 0.0,
            ..self
        }
    }

    /// Checks that masses, length, `ξ` and `g` are finite and positive and the friction
    /// coefficients finite and non-negative.
    ///
    /// # Errors
    /// [`Error::Invalid`] naming the first bad parameter.
    pub fn validate(&self) -> Result<()> {
        let positive = [
            ("trolley_mass", self.trolley_mass),
            ("payload_mass", self.payload_mass),
            ("rope_length", self.rope_length),
            ("xi", self.xi),
            ("g", self.g),
        ];
        for (name, v) in positive {
            if !(v.is_finite() && v > 0.0) {
                return Err(Error::invalid(name, format!("finite and > 0, got {v}")));
            }
        }
        let non_negative = [
            ("coulomb", self.coulomb),
            ("viscous", self.viscous),
            ("quadratic", self.quadratic),
        ];
        for (name, v) in non_negative {
            if !(v.is_finite() && v >= 0.0) {
                return Err(Error::invalid(name, format!("finite and >= 0, got {v}")));
            }
        }
        Ok(())
    }

    /// Friction force of eq. 9 at trolley speed `v` (m/s), in N; it has the sign of `v`.
    ///
    /// `tanh` is evaluated through one `exp` (`1 − 2/(e^{2|z|} + 1)`), absolute error below
    /// 1e-15, i.e. below 5e-15 N on the Coulomb term.
    pub fn friction(&self, v: f64) -> f64 {
        self.coulomb * tanh_via_exp(v / self.xi) + self.viscous * v + self.quadratic * v.abs() * v
    }

    /// Total mechanical energy (J) of a state, with the payload's potential energy zero at
    /// rest: `½(M+m)ẋ² + m l ẋ α̇ cos α + ½ m l² α̇² + m g l (1 − cos α)`.
    pub fn energy(&self, s: &State) -> f64 {
        let (big_m, m, l) = (self.trolley_mass, self.payload_mass, self.rope_length);
        0.5 * (big_m + m) * s.dx * s.dx
            + m * l * s.dx * s.dalpha * s.alpha.cos()
            + 0.5 * m * l * l * s.dalpha * s.dalpha
            + m * self.g * l * (1.0 - s.alpha.cos())
    }

    /// Small-angle sway frequency (rad/s) with the trolley free to move and no friction:
    /// `ω² = g (M + m) / (M l)` (linearising eqs. 7–8 about rest with `F = 0`).
    pub fn sway_frequency(&self) -> f64 {
        (self.g * (self.trolley_mass + self.payload_mass) / (self.trolley_mass * self.rope_length))
            .sqrt()
    }
}

/// `tanh z = sign(z)·(1 − 2 / (e^{2|z|} + 1))`: one `exp` instead of the `expm1` of libm's
/// `tanh`, which dominated the right-hand side. The absolute error stays within a few ulps of
/// 1 (tested below 1e-15 against `f64::tanh`); the relative error grows as `|z|` falls below
/// 1e-3, which does not matter for a force term. Exactly odd; `e^{2|z|} = ∞` gives ±1; NaN
/// stays NaN.
#[inline(always)]
fn tanh_via_exp(z: f64) -> f64 {
    (1.0 - 2.0 / ((2.0 * z.abs()).exp() + 1.0)).copysign(z)
}

/// A state of the crane: positions and velocities.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct State {
    /// Trolley position in m.
    pub x: f64,
    /// Sway angle in rad, from the downward vertical; positive when the payload is displaced
    /// towards +x (payload at `x + l sin α`).
    pub alpha: f64,
    /// Trolley speed in m/s.
    pub dx: f64,
    /// Sway rate in rad/s.
    pub dalpha: f64,
}

impl State {
    fn to_vector(self) -> Vector {
        [self.x, self.alpha, self.dx, self.dalpha]
    }

    fn from_vector(v: &Vector) -> Self {
        Self {
            x: v[0],
            alpha: v[1],
            dx: v[2],
            dalpha: v[3],
        }
    }
}

/// Track end stops: beyond `[x_min, x_max]` a one-sided spring–damper buffer pushes the
/// trolley back, `F_stop = −k·d − c·ẋ` for a penetration `d`, never pulling (clamped at 0).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct EndStops {
    /// Lower end of the free track in m.
    pub x_min: f64,
    /// Upper end of the free track in m.
    pub x_max: f64,
    /// Buffer stiffness `k` in N/m.
    pub stiffness: f64,
    /// Buffer damping `c` in N·s/m.
    pub damping: f64,
}

impl EndStops {
    /// Buffers on `[x_min, x_max]` with stiffness 2e5 N/m and damping 1.4e4 N·s/m (about 0.7
    /// of critical for a 510 kg trolley): a stop within a few centimetres, still integrable.
    pub fn new(x_min: f64, x_max: f64) -> Self {
        Self {
            x_min,
            x_max,
            stiffness: 2e5,
            damping: 1.4e4,
        }
    }

    fn validate(&self) -> Result<()> {
        if !(self.x_min.is_finite() && self.x_max.is_finite() && self.x_min < self.x_max) {
            return Err(Error::invalid(
                "end stops",
                format!("finite x_min < x_max, got [{}, {}]", self.x_min, self.x_max),
            ));
        }
        let ok = self.stiffness.is_finite()
            && self.stiffness > 0.0
            && self.damping.is_finite()
            && self.damping >= 0.0;
        if !ok {
            return Err(Error::invalid(
                "end stops",
                format!(
                    "finite stiffness > 0 and damping >= 0, got {} and {}",
                    self.stiffness, self.damping
                ),
            ));
        }
        Ok(())
    }

    /// The buffer force (N) on the trolley at position `x` and speed `v`.
    pub fn force(&self, x: f64, v: f64) -> f64 {
        if x > self.x_max {
            (-(self.stiffness * (x - self.x_max)) - self.damping * v).min(0.0)
        } else if x < self.x_min {
            (self.stiffness * (self.x_min - x) - self.damping * v).max(0.0)
        } else {
            0.0
        }
    }
}

/// Sampled outputs of a simulation: `x[k]`, `alpha[k]`, … at time `k·ts`, for `k` in
/// `0..u.len()`. Sample `k + 1` is the first that feels input `u[k]` (held on
/// `[k·ts, (k+1)·ts)`), so the last input has no effect on the samples.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Trajectory {
    /// Trolley positions (m).
    pub x: Vec<f64>,
    /// Sway angles (rad).
    pub alpha: Vec<f64>,
    /// Trolley speeds (m/s).
    pub dx: Vec<f64>,
    /// Sway rates (rad/s).
    pub dalpha: Vec<f64>,
    /// Integrator work.
    pub stats: Stats,
}

impl Trajectory {
    /// The state at sample `k`.
    ///
    /// # Panics
    /// If `k` is out of range.
    #[track_caller]
    pub fn state(&self, k: usize) -> State {
        State {
            x: self.x[k],
            alpha: self.alpha[k],
            dx: self.dx[k],
            dalpha: self.dalpha[k],
        }
    }

    fn clear(&mut self) {
        self.x.clear();
        self.alpha.clear();
        self.dx.clear();
        self.dalpha.clear();
        self.stats = Stats::default();
    }

    fn push(&mut self, s: &Vector) {
        self.x.push(s[0]);
        self.alpha.push(s[1]);
        self.dx.push(s[2]);
        self.dalpha.push(s[3]);
    }
}

/// The crane plant: parameters, initial state, optional limits and integrator tolerance.
///
/// ```
/// use crane_model::{CraneParams, Plant};
///
/// let plant = Plant::new(CraneParams::table1(0.9, 10.0))?;
/// let u = vec![30.0; 50]; // 30 N for 5 s
/// let traj = plant.simulate(&u, 0.1)?;
/// assert_eq!(traj.x.len(), 50);
/// assert!(traj.x[49] > 0.0 && traj.alpha[49].abs() < 0.1);
/// # Ok::<(), crane_model::Error>(())
/// ```
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Plant {
    params: CraneParams,
    initial: State,
    saturation: Option<f64>,
    end_stops: Option<EndStops>,
    tolerance: Tolerance,
}

impl Plant {
    /// A plant at rest at the origin, without limits, with the default tolerance.
    ///
    /// # Errors
    /// [`Error::Invalid`] if the parameters fail [`CraneParams::validate`].
    pub fn new(params: CraneParams) -> Result<Self> {
        params.validate()?;
        Ok(Self {
            params,
            initial: State::default(),
            saturation: None,
            end_stops: None,
            tolerance: Tolerance::default(),
        })
    }

    /// Starts from `initial` instead of rest.
    ///
    /// # Errors
    /// [`Error::Invalid`] if a component is not finite.
    pub fn with_initial(mut self, initial: State) -> Result<Self> {
        if initial.to_vector().iter().any(|v| !v.is_finite()) {
            return Err(Error::invalid(
                "initial state",
                format!("finite components, got {initial:?}"),
            ));
        }
        self.initial = initial;
        Ok(self)
    }

    /// Saturates the input force to `[−limit, limit]` N (the drive's force limit).
    ///
    /// # Errors
    /// [`Error::Invalid`] unless `limit` is finite and > 0.
    pub fn with_saturation(mut self, limit: f64) -> Result<Self> {
        if !(limit.is_finite() && limit > 0.0) {
            return Err(Error::invalid(
                "input saturation",
                format!("finite and > 0, got {limit}"),
            ));
        }
        self.saturation = Some(limit);
        Ok(self)
    }

    /// Adds track end stops.
    ///
    /// # Errors
    /// [`Error::Invalid`] if the stops are not a finite interval or have bad coefficients.
    pub fn with_end_stops(mut self, stops: EndStops) -> Result<Self> {
        stops.validate()?;
        self.end_stops = Some(stops);
        Ok(self)
    }

    /// Uses another integrator tolerance.
    ///
    /// # Errors
    /// [`Error::Invalid`] unless both tolerances are finite and > 0.
    pub fn with_tolerance(mut self, tolerance: Tolerance) -> Result<Self> {
        tolerance.validate()?;
        self.tolerance = tolerance;
        Ok(self)
    }

    /// The parameters.
    pub fn params(&self) -> &CraneParams {
        &self.params
    }

    /// The initial state.
    pub fn initial(&self) -> State {
        self.initial
    }

    /// The integrator tolerance.
    pub fn tolerance(&self) -> Tolerance {
        self.tolerance
    }

    /// The state derivative for input force `u` (already saturated).
    pub fn derivative(&self, s: &State, u: f64) -> State {
        State::from_vector(&self.rhs(&s.to_vector(), u))
    }

    #[inline(always)]
    pub(crate) fn rhs(&self, y: &Vector, u: f64) -> Vector {
        let p = &self.params;
        let (big_m, m, l, g) = (p.trolley_mass, p.payload_mass, p.rope_length, p.g);
        let [x, a, v, w] = *y;
        let (s, c) = a.sin_cos();
        let mut force = u - p.friction(v);
        if let Some(stops) = &self.end_stops {
            force += stops.force(x, v);
        }
        let den = big_m + m * s * s;
        let centrifugal = m * l * w * w * s;
        let xdd = (force + centrifugal + m * g * s * c) / den;
        let add = -((big_m + m) * g * s + c * (force + centrifugal)) / (l * den);
        [v, w, xdd, add]
    }

    /// Simulates the response to the inputs `u` (N) sampled every `ts` seconds; see
    /// [`Trajectory`] for the sample convention.
    ///
    /// # Errors
    /// [`Error::Invalid`] if `ts` is not finite and > 0, an input is not finite or there are
    /// more than [`MAX_SAMPLES`](crate::MAX_SAMPLES) inputs;
    /// [`Error::Integration`] if the integrator fails.
    pub fn simulate(&self, u: &[f64], ts: f64) -> Result<Trajectory> {
        let mut out = Trajectory::default();
        self.simulate_into(u, ts, &mut out)?;
        Ok(out)
    }

    /// As [`Plant::simulate`], writing into `out` (whose buffers are reused).
    ///
    /// # Errors
    /// As [`Plant::simulate`].
    pub fn simulate_into(&self, u: &[f64], ts: f64, out: &mut Trajectory) -> Result<()> {
        if !(ts.is_finite() && ts > 0.0) {
            return Err(Error::invalid(
                "sample time",
                format!("finite and > 0 s, got {ts}"),
            ));
        }
        if u.len() > crate::MAX_SAMPLES {
            return Err(Error::invalid(
                "input",
                format!(
                    "at most MAX_SAMPLES = {} samples, got {}",
                    crate::MAX_SAMPLES,
                    u.len()
                ),
            ));
        }
        if let Some(k) = u.iter().position(|v| !v.is_finite()) {
            return Err(Error::invalid(
                "input",
                format!("finite forces, got {} at sample {k}", u[k]),
            ));
        }
        out.clear();
        out.x.reserve(u.len());
        out.alpha.reserve(u.len());
        out.dx.reserve(u.len());
        out.dalpha.reserve(u.len());
        let mut y = self.initial.to_vector();
        let mut h = 0.0;
        let mut stats = Stats::default();
        for (k, &uk) in u.iter().enumerate() {
            out.push(&y);
            if k + 1 == u.len() {
                break;
            }
            let uk = match self.saturation {
                Some(limit) => uk.clamp(-limit, limit),
                None => uk,
            };
            let mut f = |s: &Vector| self.rhs(s, uk);
            integrate::interval(
                &mut f,
                &mut y,
                ts,
                &mut h,
                self.tolerance,
                k as f64 * ts,
                &mut stats,
            )?;
        }
        out.stats = stats;
        Ok(())
    }

    /// Simulates and packages the result as a [`Run`] named `name` (with velocities).
    ///
    /// # Errors
    /// As [`Plant::simulate`], and [`Error::Invalid`] if `name` is not a valid run name.
    pub fn simulate_run(&self, name: &str, u: &[f64], ts: f64) -> Result<Run> {
        let traj = self.simulate(u, ts)?;
        let run = Run {
            name: name.to_owned(),
            ts,
            l: self.params.rope_length,
            m: self.params.payload_mass,
            u: u.to_vec(),
            x: traj.x,
            alpha: traj.alpha,
            dx: Some(traj.dx),
            dalpha: Some(traj.dalpha),
        };
        run.validate()?;
        Ok(run)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    #[test]
    fn friction_opposes_motion_and_is_odd() {
        let p = CraneParams::table1(1.0, 10.0);
        for v in [-2.0, -0.01, -1e-4, 1e-4, 0.01, 0.5, 3.0] {
            let f = p.friction(v);
            assert!(f * v > 0.0, "friction {f} at speed {v}");
            assert_relative_eq!(p.friction(-v), -f);
        }
        assert_relative_eq!(p.friction(1.0), 4.4 * 100f64.tanh() + 0.05 + 0.45);
    }

    #[test]
    fn tanh_through_exp_matches_libm() {
        let mut z = -40.0;
        while z <= 40.0 {
            for w in [z, z * 1e-3, z * 1e-9] {
                let d = (tanh_via_exp(w) - w.tanh()).abs();
                assert!(d < 1e-15, "tanh({w}): {d:e}");
                assert_eq!(tanh_via_exp(-w).to_bits(), (-tanh_via_exp(w)).to_bits());
            }
            z += 0.01;
        }
        assert_eq!(tanh_via_exp(1e300).to_bits(), 1f64.to_bits());
        assert_eq!(tanh_via_exp(f64::NEG_INFINITY).to_bits(), (-1f64).to_bits());
        assert_eq!(tanh_via_exp(0.0).to_bits(), 0f64.to_bits());
        assert!(tanh_via_exp(f64::NAN).is_nan());
    }

    #[test]
    fn derivative_solves_the_equations_of_motion() {
        // Put the accelerations back into eqs. 7 and 8: both residuals vanish.
        let p = CraneParams::table1(1.3, 40.0);
        let plant = Plant::new(p).unwrap();
        let s = State {
            x: 0.3,
            alpha: 0.4,
            dx: 0.7,
            dalpha: -1.1,
        };
        let u = 25.0;
        let d = plant.derivative(&s, u);
        let (big_m, m, l, g) = (p.trolley_mass, p.payload_mass, p.rope_length, p.g);
        let force = u - p.friction(s.dx);
        let r7 = (big_m + m) * d.dx + m * l * d.dalpha * s.alpha.cos()
            - m * l * s.dalpha.powi(2) * s.alpha.sin()
            - force;
        let r8 = m * l * l * d.dalpha + m * l * s.alpha.cos() * d.dx + m * g * l * s.alpha.sin();
        assert!(r7.abs() < 1e-9 && r8.abs() < 1e-9, "{r7} {r8}");
        assert_relative_eq!(d.x, s.dx);
        assert_relative_eq!(d.alpha, s.dalpha);
    }

    #[test]
    fn bad_parameters_are_rejected() {
        let good = CraneParams::table1(1.0, 10.0);
        for bad in [
            CraneParams {
                rope_length: 0.0,
                ..good
            },
            CraneParams {
                payload_mass: f64::NAN,
                ..good
            },
            CraneParams { xi: -1.0, ..good },
            CraneParams {
                coulomb: -0.1,
                ..good
            },
            CraneParams {
                quadratic: f64::INFINITY,
                ..good
            },
        ] {
            assert!(Plant::new(bad).is_err(), "{bad:?}");
        }
        let plant = Plant::new(good).unwrap();
        assert!(plant.clone().with_saturation(0.0).is_err());
        assert!(
            plant
                .clone()
                .with_end_stops(EndStops::new(1.0, -1.0))
                .is_err()
        );
        assert!(
            plant
                .clone()
                .with_initial(State {
                    x: f64::NAN,
                    ..State::default()
                })
                .is_err()
        );
        assert!(plant.simulate(&[1.0, f64::INFINITY], 0.1).is_err());
        assert!(plant.simulate(&[1.0], 0.0).is_err());
    }

    #[test]
    fn saturation_clamps_the_input() {
        let plant = Plant::new(CraneParams::table1(1.0, 10.0)).unwrap();
        let limited = plant.clone().with_saturation(50.0).unwrap();
        let a = limited.simulate(&[500.0; 20], 0.1).unwrap();
        let b = plant.simulate(&[50.0; 20], 0.1).unwrap();
        assert_eq!(a.x, b.x);
    }

    #[test]
    fn end_stops_hold_the_trolley_near_the_track() {
        let plant = Plant::new(CraneParams::table1(1.0, 10.0))
            .unwrap()
            .with_end_stops(EndStops::new(-1.0, 1.0))
            .unwrap();
        let traj = plant.simulate(&[400.0; 100], 0.1).unwrap();
        let free = Plant::new(CraneParams::table1(1.0, 10.0))
            .unwrap()
            .simulate(&[400.0; 100], 0.1)
            .unwrap();
        assert!(free.x[99] > 10.0);
        assert!(
            traj.x.iter().all(|&x| x < 1.05),
            "max {:?}",
            traj.x.iter().cloned().fold(f64::MIN, f64::max)
        );
    }

    #[test]
    fn empty_input_gives_empty_trajectory_and_one_input_the_initial_state() {
        let s = State {
            x: 1.0,
            alpha: 0.1,
            dx: 0.0,
            dalpha: 0.0,
        };
        let plant = Plant::new(CraneParams::table1(1.0, 10.0))
            .unwrap()
            .with_initial(s)
            .unwrap();
        assert!(plant.simulate(&[], 0.1).unwrap().x.is_empty());
        assert_eq!(plant.simulate(&[3.0], 0.1).unwrap().state(0), s);
    }
}
