//! The stand emulator: the crane plant behind a speed-controlled drive, read through
//! quantising encoders with measurement noise, logged by a PLC with slightly jittery time
//! stamps, in the adapter's log format.
//!
//! Drive model: the command `u = command_scale · command + command_offset` is a speed
//! reference. After a dead time of `dead_time` samples the inverter's speed loop pushes the
//! trolley with the force `F = K (r − ẋ)`, `K = (M + m_ref) / τ`, so the trolley speed follows
//! the reference as a first-order lag of time constant about `τ` (exactly `τ` at payload
//! `m_ref` without sway), while the payload's reaction and the friction of eq. 9 still act
//! through eqs. 7–8. The paper's stand ARX (Table 8) has a pole at 0.82 per 0.1 s, a time
//! constant of 0.5 s, and its MGGP terminal set starts at `u(k−5)`: a dead time of 0.5 s.

use rand::{Rng, RngExt};
use rand_distr::{Distribution, StandardNormal};
use serde::{Deserialize, Serialize};
use std::fmt::Write as _;
use std::path::Path;

use super::StandConfig;
use crate::error::{Error, Result};
use crate::integrate::{self, Stats, Vector};
use crate::plant::{CraneParams, Plant};
use crate::run::{Run, write_atomic};

/// The speed-controlled drive.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Drive {
    /// Time constant `τ` of the speed loop, s.
    pub time_constant: f64,
    /// Dead time in whole samples (PLC scan, inverter and bus delays).
    pub dead_time: usize,
    /// Payload mass `m_ref` the speed loop is tuned for, kg.
    pub reference_payload: f64,
}

impl Default for Drive {
    /// τ = 0.5 s, dead time 5 samples (0.5 s at ts = 0.1 s), tuned for 30 kg.
    fn default() -> Self {
        Self {
            time_constant: 0.5,
            dead_time: 5,
            reference_payload: 30.0,
        }
    }
}

/// The emulated stand.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Emulator {
    /// How logs are encoded (the adapter reads them back with the same configuration).
    pub config: StandConfig,
    /// The drive.
    pub drive: Drive,
    /// Crane parameters; `rope_length` and `payload_mass` are overridden per run.
    pub crane: CraneParams,
    /// Standard deviation of the position measurement noise before quantisation, m.
    pub position_noise: f64,
    /// Standard deviation of the sway measurement noise before quantisation, rad (the fork
    /// arms embracing the rope rattle).
    pub sway_noise: f64,
    /// Time stamps are `k·ts` plus, from the second sample on, a uniform jitter in
    /// `[−time_jitter, time_jitter]`, s (at most the adapter's `ts_tolerance`).
    pub time_jitter: f64,
    /// Start the hardware counters at random values (so wrap-around happens); otherwise at 0.
    pub random_counter_start: bool,
}

impl Default for Emulator {
    /// The paper's stand ([`StandConfig::default`]), the default drive, Table 1's crane,
    /// 0.1 mm and 0.5 mrad noise, 2 ms jitter, random counter starts.
    fn default() -> Self {
        Self {
            config: StandConfig::default(),
            drive: Drive::default(),
            crane: CraneParams::table1(1.0, 30.0),
            position_noise: 1e-4,
            sway_noise: 5e-4,
            time_jitter: 0.002,
            random_counter_start: true,
        }
    }
}

/// An emulated experiment: the raw log and the true (unquantised, noise-free) run.
#[derive(Clone, Debug, PartialEq)]
pub struct Emulation {
    /// The log text in the adapter's format, with `# l:` and `# m:` metadata.
    pub log: String,
    /// The truth: `u` the scaled command, `x`, `alpha` and velocities as simulated.
    pub truth: Run,
}

impl Emulator {
    /// Checks the configuration, drive and noise levels.
    ///
    /// # Errors
    /// [`Error::Invalid`] naming the first bad field.
    pub fn validate(&self) -> Result<()> {
        self.config.validate()?;
        self.crane.validate()?;
        let d = &self.drive;
        let ok = d.time_constant.is_finite()
            && d.time_constant > 0.0
            && d.reference_payload.is_finite()
            && d.reference_payload >= 0.0;
        if !ok {
            return Err(Error::invalid(
                "drive",
                format!("time_constant > 0 and reference_payload >= 0, got {d:?}"),
            ));
        }
        for (what, v) in [
            ("position_noise", self.position_noise),
            ("sway_noise", self.sway_noise),
            ("time_jitter", self.time_jitter),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(Error::invalid(
                    format!("emulator {what}"),
                    format!("finite and >= 0, got {v}"),
                ));
            }
        }
        if self.time_jitter > self.config.ts_tolerance {
            return Err(Error::invalid(
                "emulator time_jitter",
                format!(
                    "at most the adapter's ts_tolerance {}, got {}",
                    self.config.ts_tolerance, self.time_jitter
                ),
            ));
        }
        Ok(())
    }

    /// Runs the raw PLC `command` sequence (one value per sample) at rope length `l` and
    /// payload `m`, the crane starting at rest at the origin.
    ///
    /// # Errors
    /// [`Error::Invalid`] for an invalid emulator, name, `l`, `m` or a non-finite command;
    /// [`Error::Integration`] if the simulation fails.
    pub fn emulate<R: Rng + ?Sized>(
        &self,
        rng: &mut R,
        name: &str,
        l: f64,
        m: f64,
        command: &[f64],
    ) -> Result<Emulation> {
        self.validate()?;
        if command.len() > crate::MAX_SAMPLES {
            return Err(Error::invalid(
                "command",
                format!(
                    "at most MAX_SAMPLES = {} samples, got {}",
                    crate::MAX_SAMPLES,
                    command.len()
                ),
            ));
        }
        if let Some(k) = command.iter().position(|v| !v.is_finite()) {
            return Err(Error::invalid(
                "command",
                format!("finite values, got {} at sample {k}", command[k]),
            ));
        }
        let cfg = &self.config;
        let ts = cfg.ts;
        let params = CraneParams {
            rope_length: l,
            payload_mass: m,
            ..self.crane
        };
        let plant = Plant::new(params)?;
        let tol = plant.tolerance();
        let gain = (params.trolley_mass + self.drive.reference_payload) / self.drive.time_constant;
        let reference: Vec<f64> = command
            .iter()
            .map(|c| cfg.command_scale * c + cfg.command_offset)
            .collect();
        let n = command.len();
        let mut truth = Run {
            name: name.to_owned(),
            ts,
            l,
            m,
            u: reference.clone(),
            x: Vec::with_capacity(n),
            alpha: Vec::with_capacity(n),
            dx: Some(Vec::with_capacity(n)),
            dalpha: Some(Vec::with_capacity(n)),
        };
        let mut y: Vector = [0.0; 4];
        let mut h = 0.0;
        let mut stats = Stats::default();
        for k in 0..n {
            truth.x.push(y[0]);
            truth.alpha.push(y[1]);
            truth.dx.as_mut().expect("set above").push(y[2]);
            truth.dalpha.as_mut().expect("set above").push(y[3]);
            if k + 1 == n {
                break;
            }
            let r = if k >= self.drive.dead_time {
                reference[k - self.drive.dead_time]
            } else {
                cfg.command_offset
            };
            let mut f = |s: &Vector| plant.rhs(s, gain * (r - s[2]));
            integrate::interval(&mut f, &mut y, ts, &mut h, tol, k as f64 * ts, &mut stats)?;
        }
        truth.validate()?;

        let bits = cfg.counter_bits;
        let modulus = 1i128 << bits;
        let (start_x, start_a) = if self.random_counter_start {
            let mask = (1u64 << bits) - 1;
            (
                (rng.next_u64() & mask) as i128,
                (rng.next_u64() & mask) as i128,
            )
        } else {
            (0, 0)
        };
        let mx = f64::from(cfg.position_encoder.sign) / cfg.metres_per_count();
        let ma = f64::from(cfg.sway_encoder.sign) / cfg.radians_per_count();
        let c = &cfg.columns;
        let mut log = String::with_capacity(64 + n * 40);
        let _ = writeln!(log, "# crane-model stand emulator");
        let _ = writeln!(log, "# name: {name}");
        let _ = writeln!(log, "# l: {l}");
        let _ = writeln!(log, "# m: {m}");
        let _ = writeln!(log, "{},{},{},{}", c.time, c.command, c.position, c.sway);
        for (k, cmd) in command.iter().enumerate() {
            let noise_x: f64 = StandardNormal.sample(rng);
            let noise_a: f64 = StandardNormal.sample(rng);
            let jitter = if self.time_jitter > 0.0 && k > 0 {
                (rng.random::<f64>() * 2.0 - 1.0) * self.time_jitter
            } else {
                0.0
            };
            // An incremental encoder's count changes at each edge: floor of the position.
            let cx = ((truth.x[k] + self.position_noise * noise_x) * mx).floor() as i128;
            let ca = ((truth.alpha[k] + self.sway_noise * noise_a) * ma).floor() as i128;
            let wx = (start_x + cx).rem_euclid(modulus);
            let wa = (start_a + ca).rem_euclid(modulus);
            let t = k as f64 * ts + jitter;
            let _ = writeln!(log, "{t},{cmd},{wx},{wa}");
        }
        Ok(Emulation { log, truth })
    }

    /// As [`Emulator::emulate`], also writing the log to `path` atomically.
    ///
    /// # Errors
    /// As [`Emulator::emulate`], and [`Error::Io`] if writing fails.
    pub fn write_log<R: Rng + ?Sized>(
        &self,
        rng: &mut R,
        path: &Path,
        name: &str,
        l: f64,
        m: f64,
        command: &[f64],
    ) -> Result<Emulation> {
        let e = self.emulate(rng, name, l, m, command)?;
        write_atomic(path, e.log.as_bytes())?;
        Ok(e)
    }
}
