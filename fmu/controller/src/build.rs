//! Factory: one constructor for every controller kind, so a study (or the FMU) swaps only a
//! parameter (docs/design.md §8).

use crate::baselines::lqr::Lqr;
use crate::baselines::pid::Pid;
use crate::baselines::se3::Se3;
use crate::controller::{Controller, ControllerError, ControllerKind};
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
