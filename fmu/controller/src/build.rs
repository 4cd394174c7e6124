//! Factory: one constructor for every controller kind, so a study (or the FMU) swaps only a
//! parameter (docs/design.md §8).

use crate::baselines::lqr::Lqr;
use crate::baselines::pid::Pid;
use crate::baselines::se3::Se3;
use crate::controller::{Controller, ControllerError, ControllerKind};
use crate::delay::{DelayCompensated, MAX_INPUT_DELAY};
use crate::mpc::TwoLayerMpc;
use crate::reference::{DerivativeLimits, Reference, ReferenceConfig, ReferenceError};
use crate::tuning::Tuning;
use quad_model::QuadParams;
use std::sync::Arc;

/// Builds the controller `kind` for `tuning` with the nominal `model`, tracking `reference`.
/// Validates the tuning and the model first.
pub fn build_controller(
    kind: ControllerKind,
    tuning: &Tuning,
    model: &QuadParams,
    reference: Arc<Reference>,
) -> Result<Box<dyn Controller>, ControllerError> {
    tuning.validate().map_err(ControllerError::Config)?;
    model.validate()?;
    Ok(match kind {
        ControllerKind::Mpc => Box::new(TwoLayerMpc::new(tuning, model, reference, false)?),
        ControllerKind::MpcDob => Box::new(TwoLayerMpc::new(tuning, model, reference, true)?),
        ControllerKind::Pid => Box::new(Pid::new(tuning, model, reference)?),
        ControllerKind::Lqr => Box::new(Lqr::new(tuning, model, reference)?),
        ControllerKind::Se3 => Box::new(Se3::new(tuning, model, reference)?),
    })
}

/// As [`build_controller`], for a master that applies each command `input_delay` samples after
/// it was computed (0 for Gauss-Seidel with the controller stepped first, 1 for Jacobi; at most
/// [`MAX_INPUT_DELAY`]): the controller is wrapped in [`DelayCompensated`], which predicts the
/// state through the controller's own model and computes the command for the time it will be
/// applied (`crate::delay`). With `input_delay = 0` it is exactly [`build_controller`].
pub fn build_controller_with_delay(
    kind: ControllerKind,
    tuning: &Tuning,
    model: &QuadParams,
    reference: Arc<Reference>,
    input_delay: usize,
) -> Result<Box<dyn Controller>, ControllerError> {
    if input_delay > MAX_INPUT_DELAY {
        return Err(ControllerError::Config(format!(
            "input_delay = {input_delay} must be in 0..={MAX_INPUT_DELAY} samples"
        )));
    }
    let inner = build_controller(kind, tuning, model, reference)?;
    if input_delay == 0 {
        return Ok(inner);
    }
    Ok(Box::new(
        DelayCompensated::new(inner, model, tuning.dt, input_delay)?
            .with_thrust_box(tuning.attitude.t_min, tuning.attitude.t_max),
    ))
}

/// The reference a controller with `tuning` tracks: `cfg` (waypoints, times, degree, yaw) with
/// the tuning's number of control points and the derivative limits that make the flat inputs
/// fit the tuning's enforced bounds (docs/design.md §9b: bound-aware spline, `ReferenceConfig::with_limits_for`).
///
/// When no spline through the waypoints meets those limits (the spline problem is infeasible:
/// always so for the `paper` tuning, whose `tau'` rate bound no resting reference fits, docs/design.md §9b),
/// it falls back to the plain min-snap reference of docs/design.md §4 with the same control points, so the
/// tuning stays runnable (docs/design.md §6b); `reference.config().limits.any()` tells which one was built.
pub fn reference_for(
    tuning: &Tuning,
    model: &QuadParams,
    cfg: ReferenceConfig,
) -> Result<Reference, ControllerError> {
    tuning.validate().map_err(ControllerError::Config)?;
    model.validate()?;
    let plain = ReferenceConfig {
        n_ctrl: tuning.n_ctrl,
        limits: DerivativeLimits::default(),
        ..cfg
    };
    let limited = plain.clone().with_limits_for(tuning, model)?;
    match Reference::new(&limited, model) {
        Ok(r) => Ok(r),
        Err(ReferenceError::Infeasible(_)) => Ok(Reference::new(&plain, model)?),
        Err(e) => Err(e.into()),
    }
}
