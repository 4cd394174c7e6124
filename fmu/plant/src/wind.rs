//! Wind models (docs/design.md §3): none, constant, the "1 - cosine" gust of scenario 2, and Dryden
//! turbulence (MIL-F-8785C shaping filters, seeded) for Monte-Carlo studies.
//!
//! All velocities are inertial North-East-Up components (m/s), the velocity of the air mass.
//!
//! Dryden axis mapping: the MIL-F-8785C components `u, v, w` are defined along the
//! aircraft's wind axes. A hovering quadcopter has no fixed heading into the wind, so as a
//! documented simplification `u` is applied along north, `v` along east and `w` along up.

use crate::PlantError;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::StandardNormal;
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;

/// Configuration of a wind profile. Validated by [`Wind::new`].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub enum WindModel {
    /// Still air.
    None,
    /// Constant air velocity (m/s, NEU).
    Constant { velocity: [f64; 3] },
    /// Discrete "1 - cosine" gust (docs/design.md §3): `V(t) = vmax/2 (1 - cos(2 pi (t - t0)/d))` along
    /// `direction` (normalised internally) for `t0 <= t <= t0 + d`, zero outside.
    Gust {
        direction: [f64; 3],
        /// Peak speed (m/s).
        vmax: f64,
        /// Start time (s).
        t0: f64,
        /// Duration (s).
        d: f64,
    },
    /// Dryden turbulence (MIL-F-8785C), frozen field convected at `airspeed`:
    /// `H_u = sigma_u sqrt(2 L_u/(pi V)) / (1 + L_u/V s)`,
    /// `H_v,w = sigma sqrt(L/(pi V)) (1 + sqrt(3) L/V s) / (1 + L/V s)^2`,
    /// driven by seeded unit white noise, sampled exactly every `sample_time` and held in between.
    Dryden {
        /// Mean wind added to the turbulence (m/s, NEU).
        mean: [f64; 3],
        /// `[sigma_u, sigma_v, sigma_w]` (m/s).
        intensity: [f64; 3],
        /// `[L_u, L_v, L_w]` (m).
        length: [f64; 3],
        /// `V` (m/s): the speed the frozen turbulence field is convected past the vehicle.
        airspeed: f64,
        seed: u64,
        /// Sample period of the discrete filter (s).
        sample_time: f64,
    },
}

/// Which wind profile, without its parameters: the plant FMU's `wind_model` enumeration, in
/// this order.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum WindKind {
    None,
    Constant,
    Gust,
    Dryden,
}

impl WindKind {
    pub const ALL: [WindKind; 4] = [Self::None, Self::Constant, Self::Gust, Self::Dryden];

    pub fn name(self) -> &'static str {
        match self {
            Self::None => "none",
            Self::Constant => "constant",
            Self::Gust => "gust",
            Self::Dryden => "dryden",
        }
    }

    pub fn from_name(s: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|k| k.name() == s)
    }

    /// One line on the profile (the FMU's enumeration item description).
    pub fn description(self) -> &'static str {
        match self {
            Self::None => "no wind",
            Self::Constant => "constant wind wind_vmax along wind_dir",
            Self::Gust => {
                "1-cos gust: Vmax/2 (1 - cos(2 pi (t - t0)/d)) on [t0, t0 + d] along wind_dir (docs/design.md §3)"
            }
            Self::Dryden => {
                "Dryden turbulence (MIL-F-8785C), seeded, sigma = wind_intensity (vertical: half)"
            }
        }
    }
}

impl WindModel {
    /// docs/design.md §3 scenario-2 default: from the north-east (air moving toward `-(1, 1, 0)/sqrt 2`),
    /// `vmax = 25 km/h`, `t0 = 1 s`, `d = 8 s`, so the peak is at `t = 5 s`.
    pub fn paper_gust() -> Self {
        use quad_model::paper::gust;
        WindModel::Gust {
            direction: gust::DIRECTION,
            vmax: gust::VMAX_KMH / 3.6,
            t0: gust::T0,
            d: gust::DURATION,
        }
    }

    /// MIL-F-8785C low-altitude Dryden turbulence at altitude `altitude` (m, valid below
    /// 1000 ft) with the 20 ft wind speed `w20` (m/s):
    /// `sigma_w = 0.1 W20`, `sigma_u = sigma_v = sigma_w / (0.177 + 0.000823 h)^0.4`,
    /// `L_w = h`, `L_u = L_v = h / (0.177 + 0.000823 h)^1.2` (h in feet in the formulas).
    pub fn dryden_low_altitude(
        altitude: f64,
        w20: f64,
        mean: [f64; 3],
        airspeed: f64,
        seed: u64,
        sample_time: f64,
    ) -> Self {
        const FT: f64 = 0.3048;
        let h_ft = altitude / FT;
        let k = 0.177 + 0.000823 * h_ft;
        let sigma_w = 0.1 * w20;
        let sigma_uv = sigma_w / k.powf(0.4);
        let l_w = altitude;
        let l_uv = h_ft / k.powf(1.2) * FT;
        WindModel::Dryden {
            mean,
            intensity: [sigma_uv, sigma_uv, sigma_w],
            length: [l_uv, l_uv, l_w],
            airspeed,
            seed,
            sample_time,
        }
    }

    /// Light turbulence for Monte-Carlo runs, from [`Self::dryden_low_altitude`] at 6 m
    /// altitude with `W20 = 5 m/s`: `sigma_w = 0.5 m/s`, `sigma_u = sigma_v = 0.965 m/s`,
    /// `L_w = 6 m`, `L_u = L_v = 43.1 m`; convected at `V = 5 m/s` (the W20 speed), zero mean
    /// (turbulence only; add a mean with the `mean` field), sampled at 0.01 s (the docs/design.md §7
    /// communication step).
    pub fn dryden_light(seed: u64) -> Self {
        Self::dryden_low_altitude(6.0, 5.0, [0.0; 3], 5.0, seed, 0.01)
    }

    /// Rejects non-finite or meaningless parameters, naming the field.
    pub fn validate(&self) -> Result<(), PlantError> {
        match self {
            WindModel::None => Ok(()),
            WindModel::Constant { velocity } => check_vec("wind Constant velocity", velocity),
            WindModel::Gust {
                direction,
                vmax,
                t0,
                d,
            } => {
                check_vec("wind Gust direction", direction)?;
                if quad_model::kinematics::norm(*direction) == 0.0 {
                    return Err(invalid("wind Gust direction norm", 0.0, "must be > 0"));
                }
                check_finite("wind Gust vmax", *vmax)?;
                check_finite("wind Gust t0", *t0)?;
                check_positive("wind Gust d", *d)
            }
            WindModel::Dryden {
                mean,
                intensity,
                length,
                airspeed,
                seed: _,
                sample_time,
            } => {
                check_vec("wind Dryden mean", mean)?;
                for (i, name) in ["sigma_u", "sigma_v", "sigma_w"].iter().enumerate() {
                    let v = intensity[i];
                    if !v.is_finite() || v < 0.0 {
                        return Err(invalid(
                            &format!("wind Dryden intensity {name}"),
                            v,
                            "must be finite and >= 0",
                        ));
                    }
                }
                for (i, name) in ["L_u", "L_v", "L_w"].iter().enumerate() {
                    check_positive(&format!("wind Dryden length {name}"), length[i])?;
                }
                check_positive("wind Dryden airspeed", *airspeed)?;
                check_positive("wind Dryden sample_time", *sample_time)
            }
        }
    }
}

fn invalid(what: &str, value: f64, why: &'static str) -> PlantError {
    PlantError::Invalid {
        what: what.to_string(),
        value,
        why,
    }
}

fn check_finite(what: &str, v: f64) -> Result<(), PlantError> {
    if v.is_finite() {
        Ok(())
    } else {
        Err(invalid(what, v, "must be finite"))
    }
}

fn check_positive(what: &str, v: f64) -> Result<(), PlantError> {
    if v.is_finite() && v > 0.0 {
        Ok(())
    } else {
        Err(invalid(what, v, "must be finite and > 0"))
    }
}

fn check_vec(what: &str, v: &[f64; 3]) -> Result<(), PlantError> {
    for (i, x) in v.iter().enumerate() {
        check_finite(&format!("{what}[{i}]"), *x)?;
    }
    Ok(())
}

/// `1 - e^-x sum_{k=0..n} x^k/k!` (the regularised lower incomplete gamma `P(n+1, x)`) without
/// the cancellation of the direct form at small `x` (`x = 2 Ts V/L` is often ~1e-3).
fn gamma_tail(n: u32, x: f64) -> f64 {
    if x < 1.0 {
        // e^-x sum_{k>n} x^k/k!: positive terms, decreasing fast for x < 1.
        let mut term = 1.0;
        for k in 1..=n + 1 {
            term *= x / f64::from(k);
        }
        let mut sum = 0.0;
        let mut k = n + 1;
        while term > sum * 1e-18 && k < n + 60 {
            sum += term;
            k += 1;
            term *= x / f64::from(k);
        }
        (-x).exp() * sum
    } else {
        let mut term = 1.0;
        let mut sum = 1.0;
        for k in 1..=n {
            term *= x / f64::from(k);
            sum += term;
        }
        1.0 - (-x).exp() * sum
    }
}

/// First-order Dryden filter (`u`): state `x' = -a x + n`, unit-intensity white noise `n`,
/// output `y = c x`. Discretised exactly: `x+ = ad x + g N(0,1)`.
#[derive(Clone, Debug)]
struct FirstOrder {
    ad: f64,
    g: f64,
    /// Stationary standard deviation of `x`, for the initial draw.
    p0: f64,
    c: f64,
}

impl FirstOrder {
    /// `H_u = sigma sqrt(2 L/(pi V)) / (1 + L/V s) = K a/(s + a)`, `a = V/L`. MIL-F-8785C's
    /// "unit white noise" has a unit one-sided PSD over `omega >= 0`, i.e. intensity `pi`,
    /// folded into `c` so that the output variance is `sigma^2`.
    fn new(sigma: f64, l: f64, v: f64, ts: f64) -> Self {
        let a = v / l;
        let k = sigma * (2.0 * l / (PI * v)).sqrt();
        let x = 2.0 * a * ts;
        FirstOrder {
            ad: (-a * ts).exp(),
            g: (gamma_tail(0, x) / (2.0 * a)).sqrt(),
            p0: (1.0 / (2.0 * a)).sqrt(),
            c: PI.sqrt() * k * a,
        }
    }
}

/// Second-order Dryden filter (`v`, `w`): `x1' = x2`, `x2' = -a^2 x1 - 2a x2 + n`,
/// `y = c . x`, with `H = K (a^2 + sqrt(3) a s)/(s + a)^2`, `a = V/L`.
#[derive(Clone, Debug)]
struct SecondOrder {
    ad: [[f64; 2]; 2],
    /// Lower Cholesky factor of the exact discrete noise covariance.
    chol: [[f64; 2]; 2],
    /// Stationary standard deviations of `x1`, `x2` (uncorrelated), for the initial draw.
    p0: [f64; 2],
    c: [f64; 2],
}

impl SecondOrder {
    fn new(sigma: f64, l: f64, v: f64, ts: f64) -> Self {
        let a = v / l;
        let k = sigma * (l / (PI * v)).sqrt();
        let e = (-a * ts).exp();
        // e^{A t} = e^{-a t} (I + N t), N = [[a, 1], [-a^2, -a]], N^2 = 0 (double pole at -a).
        let ad = [
            [e * (1.0 + a * ts), e * ts],
            [-e * a * a * ts, e * (1.0 - a * ts)],
        ];
        // Q = int_0^Ts e^{A t} B B' e^{A' t} dt in closed form, with e^{A t} B = e^{-a t}[t, 1 - a t]:
        // Q11 = P(3,x)/(4a^3), Q12 = e^{-x} Ts^2/2, Q22 = (x e^{-x} + P(3,x)/2)/(2a), x = 2 a Ts.
        let x = 2.0 * a * ts;
        let g2 = gamma_tail(2, x);
        let q11 = g2 / (4.0 * a * a * a);
        let q12 = (-x).exp() * ts * ts / 2.0;
        let q22 = (x * (-x).exp() + 0.5 * g2) / (2.0 * a);
        let l11 = q11.sqrt();
        let l21 = q12 / l11;
        let l22 = (q22 - l21 * l21).max(0.0).sqrt();
        SecondOrder {
            ad,
            chol: [[l11, 0.0], [l21, l22]],
            // Stationary covariance of x'' + 2a x' + a^2 x = n: diag(1/(4a^3), 1/(4a)).
            p0: [(1.0 / (4.0 * a * a * a)).sqrt(), (1.0 / (4.0 * a)).sqrt()],
            c: [PI.sqrt() * k * a * a, PI.sqrt() * k * 3f64.sqrt() * a],
        }
    }
}

/// Dryden runtime: the filters, their states and the RNG.
#[derive(Clone, Debug)]
struct Dryden {
    mean: [f64; 3],
    seed: u64,
    ts: f64,
    fu: FirstOrder,
    fv: SecondOrder,
    fw: SecondOrder,
    rng: ChaCha8Rng,
    /// Index `k` of the current sample (valid over `[k Ts, (k+1) Ts)`).
    k: u64,
    /// Filter states `[x_u, x_v1, x_v2, x_w1, x_w2]` at sample `k`.
    x: [f64; 5],
}

impl Dryden {
    fn normal(&mut self) -> f64 {
        self.rng.sample(StandardNormal)
    }

    /// Back to sample 0, the state drawn from the stationary distribution so the turbulence is
    /// statistically stationary from `t = 0`.
    fn reset(&mut self) {
        self.rng = ChaCha8Rng::seed_from_u64(self.seed);
        self.k = 0;
        let n: [f64; 5] = std::array::from_fn(|_| self.normal());
        self.x = [
            self.fu.p0 * n[0],
            self.fv.p0[0] * n[1],
            self.fv.p0[1] * n[2],
            self.fw.p0[0] * n[3],
            self.fw.p0[1] * n[4],
        ];
    }

    fn advance(&mut self) {
        let n: [f64; 5] = std::array::from_fn(|_| self.normal());
        let x = self.x;
        let second = |f: &SecondOrder, x1: f64, x2: f64, n1: f64, n2: f64| {
            [
                f.ad[0][0] * x1 + f.ad[0][1] * x2 + f.chol[0][0] * n1,
                f.ad[1][0] * x1 + f.ad[1][1] * x2 + f.chol[1][0] * n1 + f.chol[1][1] * n2,
            ]
        };
        let v = second(&self.fv, x[1], x[2], n[1], n[2]);
        let w = second(&self.fw, x[3], x[4], n[3], n[4]);
        self.x = [self.fu.ad * x[0] + self.fu.g * n[0], v[0], v[1], w[0], w[1]];
        self.k += 1;
    }

    fn output(&self) -> [f64; 3] {
        let x = self.x;
        [
            self.mean[0] + self.fu.c * x[0],
            self.mean[1] + self.fv.c[0] * x[1] + self.fv.c[1] * x[2],
            self.mean[2] + self.fw.c[0] * x[3] + self.fw.c[1] * x[4],
        ]
    }
}

#[derive(Clone, Debug)]
enum Runtime {
    None,
    Constant([f64; 3]),
    Gust {
        unit: [f64; 3],
        vmax: f64,
        t0: f64,
        d: f64,
    },
    Dryden(Box<Dryden>),
}

/// Tags of the saved wind state, one per model.
const TAG_NONE: f64 = 0.0;
const TAG_CONSTANT: f64 = 1.0;
const TAG_GUST: f64 = 2.0;
const TAG_DRYDEN: f64 = 3.0;
const DRYDEN_STATE_LEN: usize = 1 + 2 + 2 + 5 + 4;

/// The dynamic part of a [`Wind`] at some time ([`Wind::mark`]).
#[derive(Clone, Debug)]
pub struct WindMark(Option<(ChaCha8Rng, u64, [f64; 5])>);

/// A wind model with its internal state (filter states and RNG for Dryden).
#[derive(Clone, Debug)]
pub struct Wind {
    model: WindModel,
    rt: Runtime,
}

impl Wind {
    pub fn new(model: WindModel) -> Result<Wind, PlantError> {
        model.validate()?;
        let rt = match &model {
            WindModel::None => Runtime::None,
            WindModel::Constant { velocity } => Runtime::Constant(*velocity),
            WindModel::Gust {
                direction,
                vmax,
                t0,
                d,
            } => {
                let n = quad_model::kinematics::norm(*direction);
                Runtime::Gust {
                    unit: direction.map(|c| c / n),
                    vmax: *vmax,
                    t0: *t0,
                    d: *d,
                }
            }
            WindModel::Dryden {
                mean,
                intensity,
                length,
                airspeed,
                seed,
                sample_time,
            } => {
                let (v, ts) = (*airspeed, *sample_time);
                let mut dr = Dryden {
                    mean: *mean,
                    seed: *seed,
                    ts,
                    fu: FirstOrder::new(intensity[0], length[0], v, ts),
                    fv: SecondOrder::new(intensity[1], length[1], v, ts),
                    fw: SecondOrder::new(intensity[2], length[2], v, ts),
                    rng: ChaCha8Rng::seed_from_u64(*seed),
                    k: 0,
                    x: [0.0; 5],
                };
                dr.reset();
                Runtime::Dryden(Box::new(dr))
            }
        };
        Ok(Wind { model, rt })
    }

    pub fn model(&self) -> &WindModel {
        &self.model
    }

    /// Air velocity (m/s, NEU) at time `t` (s).
    ///
    /// Dryden: advances the filter to the sample containing `t`, i.e. index
    /// `floor(t/Ts + 1e-9)` (the tolerance puts grid times that round just below a sample
    /// boundary onto it), and returns that held sample. Times must be non-decreasing: the
    /// filter cannot run backward, so an earlier `t` (or `t < 0`) gets the current sample;
    /// call [`Wind::reset`] to replay. The series depends only on the seed, not on how often
    /// it is queried; a forward jump costs one filter update per skipped sample.
    pub fn velocity_at(&mut self, t: f64) -> [f64; 3] {
        match &mut self.rt {
            Runtime::None => [0.0; 3],
            Runtime::Constant(v) => *v,
            Runtime::Gust { unit, vmax, t0, d } => {
                let s = t - *t0;
                if (0.0..=*d).contains(&s) {
                    let v = 0.5 * *vmax * (1.0 - (2.0 * PI * s / *d).cos());
                    unit.map(|c| c * v)
                } else {
                    [0.0; 3]
                }
            }
            Runtime::Dryden(dr) => {
                let target = (t / dr.ts + 1e-9).floor();
                // NaN compares false: keep the current sample.
                if target > dr.k as f64 {
                    let target = target as u64;
                    while dr.k < target {
                        dr.advance();
                    }
                }
                dr.output()
            }
        }
    }

    /// What a step may change (the Dryden sample index, filter states and random stream;
    /// nothing for the other models), to go back to with [`Wind::rewind`] when the step is not
    /// kept. A clone would do as well but allocates (the Dryden runtime is boxed), once per
    /// communication step.
    pub fn mark(&self) -> WindMark {
        WindMark(match &self.rt {
            Runtime::Dryden(d) => Some((d.rng.clone(), d.k, d.x)),
            _ => None,
        })
    }

    /// Back to what [`Wind::mark`] of this wind took.
    pub fn rewind(&mut self, mark: &WindMark) {
        if let (Runtime::Dryden(d), Some((rng, k, x))) = (&mut self.rt, &mark.0) {
            d.rng = rng.clone();
            d.k = *k;
            d.x = *x;
        }
    }

    /// Back to the state right after construction.
    pub fn reset(&mut self) {
        if let Runtime::Dryden(dr) = &mut self.rt {
            dr.reset();
        }
    }

    /// Internal state: `[tag]` for the stateless models; for Dryden
    /// `[tag, seed (2 x u32), sample index (2 x u32), 5 filter states, RNG word position (4 x u32)]`,
    /// integers split in 32-bit halves so f64 holds them exactly.
    pub fn save_state(&self) -> Vec<f64> {
        match &self.rt {
            Runtime::None => vec![TAG_NONE],
            Runtime::Constant(_) => vec![TAG_CONSTANT],
            Runtime::Gust { .. } => vec![TAG_GUST],
            Runtime::Dryden(dr) => {
                let mut s = Vec::with_capacity(DRYDEN_STATE_LEN);
                s.push(TAG_DRYDEN);
                push_u64(&mut s, dr.seed);
                push_u64(&mut s, dr.k);
                s.extend_from_slice(&dr.x);
                let wp = dr.rng.get_word_pos();
                push_u64(&mut s, (wp >> 64) as u64);
                push_u64(&mut s, wp as u64);
                s
            }
        }
    }

    /// Restores a [`Wind::save_state`] taken from a wind built from the same model. Leaves the
    /// state unchanged on error.
    pub fn load_state(&mut self, s: &[f64]) -> Result<(), PlantError> {
        let bad = |why: String| PlantError::BadSavedState(format!("wind: {why}"));
        let (tag, len) = match &self.rt {
            Runtime::None => (TAG_NONE, 1),
            Runtime::Constant(_) => (TAG_CONSTANT, 1),
            Runtime::Gust { .. } => (TAG_GUST, 1),
            Runtime::Dryden(_) => (TAG_DRYDEN, DRYDEN_STATE_LEN),
        };
        if s.first() != Some(&tag) {
            return Err(bad(format!(
                "model tag {:?} does not match this wind model (tag {tag})",
                s.first()
            )));
        }
        if s.len() != len {
            return Err(bad(format!("length {} != {len}", s.len())));
        }
        if let Runtime::Dryden(dr) = &mut self.rt {
            let seed = read_u64(&s[1..3]).ok_or_else(|| bad("seed is not two u32".into()))?;
            if seed != dr.seed {
                return Err(bad(format!(
                    "saved seed {seed} != configured seed {}",
                    dr.seed
                )));
            }
            let k = read_u64(&s[3..5]).ok_or_else(|| bad("sample index is not two u32".into()))?;
            let x: [f64; 5] = std::array::from_fn(|i| s[5 + i]);
            if let Some(i) = x.iter().position(|v| !v.is_finite()) {
                return Err(bad(format!(
                    "Dryden filter state [{i}] = {} is not finite",
                    x[i]
                )));
            }
            let hi = read_u64(&s[10..12]).ok_or_else(|| bad("RNG word position".into()))?;
            let lo = read_u64(&s[12..14]).ok_or_else(|| bad("RNG word position".into()))?;
            dr.k = k;
            dr.x = x;
            dr.rng = ChaCha8Rng::seed_from_u64(seed);
            dr.rng.set_word_pos((u128::from(hi) << 64) | u128::from(lo));
        }
        Ok(())
    }
}

fn push_u64(s: &mut Vec<f64>, v: u64) {
    s.push((v >> 32) as f64);
    s.push((v & 0xffff_ffff) as f64);
}

fn read_u64(s: &[f64]) -> Option<u64> {
    let half =
        |x: f64| (x.fract() == 0.0 && (0.0..4_294_967_296.0).contains(&x)).then_some(x as u64);
    Some((half(s[0])? << 32) | half(s[1])?)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gamma_tail_matches_direct_form_where_both_are_accurate() {
        for n in 0..3u32 {
            for &x in &[0.5, 0.9, 0.999, 1.0, 1.5, 3.0] {
                let mut term = 1.0;
                let mut sum = 1.0;
                for k in 1..=n {
                    term *= x / f64::from(k);
                    sum += term;
                }
                let direct = 1.0 - (-x).exp() * sum;
                let rel = (gamma_tail(n, x) - direct).abs() / direct;
                assert!(rel < 1e-13, "n={n} x={x} rel={rel}");
            }
        }
        // Small x: leading term x^(n+1)/(n+1)!.
        let x = 1e-6;
        assert!((gamma_tail(2, x) / (x * x * x / 6.0) - 1.0).abs() < 1e-5);
    }

    #[test]
    fn second_order_discretisation_is_stationary() {
        // Exact discretisation: P = Ad P Ad' + Q for the stationary P = diag(1/(4a^3), 1/(4a)).
        let (l, v, ts) = (6.0, 5.0, 0.01);
        let f = SecondOrder::new(0.5, l, v, ts);
        let p = [f.p0[0] * f.p0[0], f.p0[1] * f.p0[1]];
        let q11 = f.chol[0][0] * f.chol[0][0];
        let q12 = f.chol[1][0] * f.chol[0][0];
        let q22 = f.chol[1][0] * f.chol[1][0] + f.chol[1][1] * f.chol[1][1];
        let a = f.ad;
        let r11 = a[0][0] * a[0][0] * p[0] + a[0][1] * a[0][1] * p[1] + q11;
        let r12 = a[0][0] * a[1][0] * p[0] + a[0][1] * a[1][1] * p[1] + q12;
        let r22 = a[1][0] * a[1][0] * p[0] + a[1][1] * a[1][1] * p[1] + q22;
        assert!((r11 / p[0] - 1.0).abs() < 1e-10, "{r11} vs {}", p[0]);
        assert!(r12.abs() < 1e-10 * (p[0] * p[1]).sqrt(), "{r12}");
        assert!((r22 / p[1] - 1.0).abs() < 1e-10, "{r22} vs {}", p[1]);
        // Output variance c P c' = sigma^2.
        let var = f.c[0] * f.c[0] * p[0] + f.c[1] * f.c[1] * p[1];
        assert!((var / 0.25 - 1.0).abs() < 1e-12, "{var}");
        let u = FirstOrder::new(1.2, 43.0, 5.0, ts);
        let pu = u.p0 * u.p0;
        assert!(((u.ad * u.ad * pu + u.g * u.g) / pu - 1.0).abs() < 1e-12);
        assert!((u.c * u.c * pu / 1.44 - 1.0).abs() < 1e-12);
    }

    #[test]
    fn save_load_round_trips_word_position_and_sample_index() {
        let mut w = Wind::new(WindModel::dryden_light(7)).unwrap();
        w.velocity_at(3.337);
        let s = w.save_state();
        let a: Vec<[f64; 3]> = (0..200)
            .map(|i| w.velocity_at(3.34 + 0.01 * i as f64))
            .collect();
        let mut w2 = Wind::new(WindModel::dryden_light(7)).unwrap();
        w2.load_state(&s).unwrap();
        let b: Vec<[f64; 3]> = (0..200)
            .map(|i| w2.velocity_at(3.34 + 0.01 * i as f64))
            .collect();
        assert_eq!(a, b);
        let mut other = Wind::new(WindModel::dryden_light(8)).unwrap();
        let e = other.load_state(&s).unwrap_err().to_string();
        assert!(e.contains("seed"), "{e}");
        let mut gust = Wind::new(WindModel::paper_gust()).unwrap();
        assert!(gust.load_state(&s).is_err());
    }
}
