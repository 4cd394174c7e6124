//! The one random generator of the sweeps (docs/sweeps.md §3), implemented the same way in
//! `scripts/quadfmu/sweeps.py`: SplitMix64 with random access, one block of 2^32 outputs per
//! run, a fixed slot per quantity, so run `i` depends on the seed and the definition only, never
//! on `--runs`, the number of workers or the order the runs finish in.

use super::definition::{Definition, WindKind};

/// SplitMix64's increment (the golden ratio in 64-bit fixed point).
pub const GAMMA: u64 = 0x9E37_79B9_7F4A_7C15;
/// Outputs reserved for each run: run `i` uses outputs `i * RUN_STRIDE + slot`.
pub const RUN_STRIDE: u64 = 1 << 32;

/// Slots of one run (docs/sweeps.md §3.2). Every slot is drawn whatever the run's wind model.
pub const SLOT_WIND_MODEL: u64 = 0;
pub const SLOT_DRYDEN_SEED: u64 = 1;
pub const SLOT_DRYDEN_INTENSITY: u64 = 2;
pub const SLOT_GUST_SPEED: u64 = 3;
pub const SLOT_GUST_DIRECTION: u64 = 4;
/// The factor of the `k`-th parameter of `mismatch.parameters` is slot `SLOT_MISMATCH + k`.
pub const SLOT_MISMATCH: u64 = 5;

/// SplitMix64's output function (Steele, Lea, Flood 2014; Vigna's `splitmix64.c`).
pub fn mix64(z: u64) -> u64 {
    let z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    let z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// Output number `n` (from 0) of SplitMix64 seeded with `seed`: the state after `n + 1`
/// increments, mixed.
pub fn splitmix64_at(seed: u64, n: u64) -> u64 {
    mix64(seed.wrapping_add(GAMMA.wrapping_mul(n.wrapping_add(1))))
}

/// The 64-bit draw of `slot` in `run`.
pub fn draw(seed: u64, run: usize, slot: u64) -> u64 {
    splitmix64_at(
        seed,
        (run as u64).wrapping_mul(RUN_STRIDE).wrapping_add(slot),
    )
}

/// A double in [0, 1): the top 53 bits times 2^-53 (exact).
pub fn unit(x: u64) -> f64 {
    (x >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
}

/// `lo + (hi - lo) * unit(x)`, in this order of operations (docs/sweeps.md §3.3).
pub fn uniform(x: u64, lo: f64, hi: f64) -> f64 {
    lo + (hi - lo) * unit(x)
}

/// An integer in `lo..=hi`: `lo + floor((x >> 11) * (hi - lo + 1) / 2^53)`, in integers.
pub fn integer(x: u64, lo: i64, hi: i64) -> i64 {
    let span = (hi as i128 - lo as i128 + 1) as u128;
    (lo as i128 + (((x >> 11) as u128 * span) >> 53) as i128) as i64
}

/// An index in `0..n`: `floor((x >> 11) * n / 2^53)`, in integers.
pub fn index(x: u64, n: usize) -> usize {
    (((x >> 11) as u128 * n as u128) >> 53) as usize
}

/// The wind of one run.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Wind {
    /// Plant `wind_model = none`.
    None,
    /// Plant `wind_model = gust`: peak speed (m/s) and the horizontal direction the air moves
    /// toward (deg from north toward east).
    Gust { speed: f64, direction_deg: f64 },
    /// Plant `wind_model = dryden`: `wind_seed` and `wind_intensity` (m/s).
    Dryden { seed: i32, intensity: f64 },
}

impl Wind {
    pub fn kind(&self) -> WindKind {
        match self {
            Wind::None => WindKind::None,
            Wind::Gust { .. } => WindKind::Gust,
            Wind::Dryden { .. } => WindKind::Dryden,
        }
    }
}

/// The drawn conditions of one run: its wind and the factors of `mismatch.parameters`.
#[derive(Clone, Debug, PartialEq)]
pub struct Conditions {
    pub run: usize,
    pub wind: Wind,
    pub factors: Vec<f64>,
}

/// The conditions of `run` under `def` (docs/sweeps.md §3.2).
pub fn conditions(def: &Definition, run: usize) -> Conditions {
    let d = |slot: u64| draw(def.seed, run, slot);
    let w = &def.wind;
    let wind = match w.models[index(d(SLOT_WIND_MODEL), w.models.len())] {
        WindKind::None => Wind::None,
        WindKind::Gust => Wind::Gust {
            speed: uniform(d(SLOT_GUST_SPEED), w.gust_speed.0, w.gust_speed.1),
            direction_deg: uniform(
                d(SLOT_GUST_DIRECTION),
                w.gust_direction.0,
                w.gust_direction.1,
            ),
        },
        WindKind::Dryden => Wind::Dryden {
            // The definition keeps the range inside i32 (definition.rs).
            seed: integer(d(SLOT_DRYDEN_SEED), w.dryden_seed.0, w.dryden_seed.1) as i32,
            intensity: uniform(
                d(SLOT_DRYDEN_INTENSITY),
                w.dryden_intensity.0,
                w.dryden_intensity.1,
            ),
        },
    };
    let m = def.mismatch.half_width;
    let factors = (0..def.mismatch.parameters.len() as u64)
        .map(|k| 1.0 + uniform(d(SLOT_MISMATCH + k), -m, m))
        .collect();
    Conditions { run, wind, factors }
}

/// The conditions of runs `0..def.runs`.
pub fn all_conditions(def: &Definition) -> Vec<Conditions> {
    (0..def.runs).map(|i| conditions(def, i)).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The published first outputs of SplitMix64 (Vigna's reference `splitmix64.c`).
    #[test]
    fn splitmix64_matches_the_reference_outputs() {
        let seed0 = [
            0xE220_A839_7B1D_CDAF,
            0x6E78_9E6A_A1B9_65F4,
            0x06C4_5D18_8009_454F,
            0xF88B_B8A8_724C_81EC,
            0x1B39_896A_51A8_749B,
        ];
        for (n, x) in seed0.iter().enumerate() {
            assert_eq!(splitmix64_at(0, n as u64), *x, "seed 0, output {n}");
        }
        assert_eq!(splitmix64_at(1_234_567, 0), 6_457_827_717_110_365_317);
        assert_eq!(splitmix64_at(1_234_567, 1), 3_203_168_211_198_807_973);
        // Random access equals the sequential generator.
        let mut state = 42u64;
        for n in 0..100 {
            state = state.wrapping_add(GAMMA);
            assert_eq!(splitmix64_at(42, n), mix64(state));
        }
    }

    #[test]
    fn run_blocks_and_slots() {
        assert_eq!(draw(7, 0, 3), splitmix64_at(7, 3));
        assert_eq!(draw(7, 2, 5), splitmix64_at(7, 2 * (1 << 32) + 5));
        // Fixed known values of the sweep's draws (also pinned in scripts/tests/test_sweep_pure.py).
        assert_eq!(draw(1, 0, 0), 0x910A_2DEC_8902_5CC1);
        assert_eq!(draw(1, 3, 4), 0x15F3_DEB0_7192_D106);
    }

    #[test]
    fn conversions_are_exact() {
        assert_eq!(unit(0), 0.0);
        assert_eq!(unit(u64::MAX), 1.0 - 2f64.powi(-53));
        assert_eq!(unit(1 << 63), 0.5);
        assert_eq!(uniform(1 << 63, 2.0, 10.0), 6.0);
        assert_eq!(
            uniform(u64::MAX, -0.05, 0.05),
            -0.05 + 0.1 * (1.0 - 2f64.powi(-53))
        );
        assert_eq!(integer(0, 1, 2_147_483_647), 1);
        assert_eq!(integer(u64::MAX, 1, 2_147_483_647), 2_147_483_647);
        assert_eq!(integer(1 << 63, -3, 3), 0);
        assert_eq!(
            integer(u64::MAX, -2_147_483_648, 2_147_483_647),
            2_147_483_647
        );
        assert_eq!(index(0, 3), 0);
        assert_eq!(index(u64::MAX, 3), 2);
        assert_eq!(index((1 << 63) - 1, 2), 0);
        assert_eq!(index(1 << 63, 2), 1);
    }
}
