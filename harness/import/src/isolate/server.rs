//! The FMU process: opens one FMU and runs its instances for the host ([`serve`]).

use std::collections::HashMap;
use std::io::{BufReader, BufWriter};
use std::os::unix::net::UnixStream;
use std::path::Path;

use super::proto::{FrameError, Id, Request, Response, WireError, read_frame, write_frame};
use crate::fmu::{Fmu, FmuError, Instance, LogOptions, StepOutcome};

/// Serves the host at `socket` until it closes the connection: the body of the hidden
/// subcommand the host re-executes itself with (`harness fmu-server SOCKET`).
pub fn serve(socket: &Path) -> Result<(), String> {
    let stream = UnixStream::connect(socket).map_err(|e| format!("{}: {e}", socket.display()))?;
    let mut reader = BufReader::new(stream.try_clone().map_err(|e| e.to_string())?);
    let mut writer = BufWriter::new(stream);
    let (mut rbuf, mut wbuf) = (Vec::new(), Vec::new());
    let mut fmu: Option<Fmu> = None;
    let mut instances: HashMap<Id, Instance> = HashMap::new();
    // Each instance's log is drained after every call and sent on (the host applies the cap):
    // only what one call logs is held here, up to 256 MiB of it.
    let log = LogOptions {
        keep_records: usize::MAX,
        keep_bytes: 256 << 20,
        ..LogOptions::default()
    };
    // After a deferred call failed: skip up to and including the next request not deferred.
    let mut skipping = false;
    loop {
        let request: Request = match read_frame(&mut reader, &mut rbuf) {
            Ok(r) => r,
            Err(FrameError::Closed) => return Ok(()),
            Err(e) => return Err(e.to_string()),
        };
        let (request, deferred) = match request {
            Request::Deferred(r) => (*r, true),
            r => (r, false),
        };
        // Lifecycle requests are never skipped (an instance is freed whatever failed).
        let lifecycle = matches!(
            request,
            Request::Instantiate { .. } | Request::Free { .. } | Request::Open { .. }
        );
        if skipping && !lifecycle {
            skipping = deferred;
            write_frame(&mut writer, &mut wbuf, &Response::Skipped).map_err(|e| e.to_string())?;
            continue;
        }
        skipping = false;
        let id = request_id(&request);
        let response = match (&fmu, request) {
            (None, Request::Open { path, parent }) => match Fmu::open_in(&path, &parent) {
                Ok(f) => {
                    let xml =
                        std::fs::read_to_string(f.extracted_dir().join("modelDescription.xml"))
                            .map_err(|e| e.to_string());
                    let warnings = f.warnings().to_vec();
                    fmu = Some(f);
                    match xml {
                        Ok(xml) => Response::Opened { xml, warnings },
                        Err(message) => Response::Error(WireError::Other { message }),
                    }
                }
                Err(e) => Response::Error(WireError::from(&e)),
            },
            (None, _) | (Some(_), Request::Open { .. }) => {
                return Err("protocol: Open must come first, and once".into());
            }
            (Some(f), Request::Instantiate { id, name, logging }) => {
                match f.instantiate_logged(&name, logging, &log) {
                    Ok(inst) => {
                        instances.insert(id, inst);
                        Response::Done
                    }
                    Err(e) => Response::Error(WireError::from(&e)),
                }
            }
            (Some(_), Request::Free { id }) => {
                instances.remove(&id);
                Response::Done
            }
            (Some(_), request) => match instances.get_mut(&id.unwrap_or(u64::MAX)) {
                None => Response::Error(WireError::Other {
                    message: format!("protocol: no instance {id:?}"),
                }),
                Some(inst) => match call(inst, request) {
                    Ok(r) => r,
                    Err(e) => Response::Error(WireError::from(&e)),
                },
            },
        };
        if let Some(id) = id
            && let Some(inst) = instances.get(&id)
        {
            for record in inst.take_log() {
                let log = Response::Log {
                    id,
                    record: record.into(),
                };
                write_frame(&mut writer, &mut wbuf, &log).map_err(|e| e.to_string())?;
            }
        }
        if deferred && matches!(response, Response::Error(_)) {
            skipping = true;
        }
        match write_frame(&mut writer, &mut wbuf, &response) {
            Ok(()) => {}
            Err(FrameError::Closed) => return Ok(()),
            Err(e) => return Err(e.to_string()),
        }
    }
}

fn request_id(r: &Request) -> Option<Id> {
    Some(match r {
        Request::Open { .. } => return None,
        Request::Instantiate { id, .. }
        | Request::Free { id }
        | Request::SetupExperiment { id, .. }
        | Request::EnterInitializationMode { id }
        | Request::ExitInitializationMode { id }
        | Request::Terminate { id }
        | Request::DoStep { id, .. }
        | Request::GetReal { id, .. }
        | Request::GetInteger { id, .. }
        | Request::GetBoolean { id, .. }
        | Request::GetString { id, .. }
        | Request::SetReal { id, .. }
        | Request::SetInteger { id, .. }
        | Request::SetBoolean { id, .. }
        | Request::SetString { id, .. }
        | Request::DoStepRead { id, .. } => *id,
        Request::Deferred(r) => return request_id(r),
    })
}

fn call(inst: &mut Instance, request: Request) -> Result<Response, FmuError> {
    Ok(match request {
        Request::SetupExperiment {
            start,
            stop,
            tolerance,
            ..
        } => {
            inst.setup_experiment(start, stop, tolerance)?;
            Response::Done
        }
        Request::EnterInitializationMode { .. } => {
            inst.enter_initialization_mode()?;
            Response::Done
        }
        Request::ExitInitializationMode { .. } => {
            inst.exit_initialization_mode()?;
            Response::Done
        }
        Request::Terminate { .. } => {
            inst.terminate()?;
            Response::Done
        }
        Request::DoStep { t, h, .. } => match inst.do_step(t, h)? {
            StepOutcome::Ok => Response::Step(None),
            StepOutcome::Discard {
                terminated,
                last_successful_time,
            } => Response::Step(Some((terminated, last_successful_time))),
        },
        Request::DoStepRead {
            t,
            h,
            reals,
            ints,
            bools,
            ..
        } => match inst.do_step(t, h)? {
            StepOutcome::Ok => Response::StepRead {
                outcome: None,
                reals: if reals.is_empty() {
                    Vec::new()
                } else {
                    inst.get_real(&reals)?
                },
                ints: if ints.is_empty() {
                    Vec::new()
                } else {
                    inst.get_integer(&ints)?
                },
                bools: if bools.is_empty() {
                    Vec::new()
                } else {
                    inst.get_boolean(&bools)?
                },
            },
            StepOutcome::Discard {
                terminated,
                last_successful_time,
            } => Response::StepRead {
                outcome: Some((terminated, last_successful_time)),
                reals: Vec::new(),
                ints: Vec::new(),
                bools: Vec::new(),
            },
        },
        Request::GetReal { vrs, .. } => Response::Reals(inst.get_real(&vrs)?),
        Request::GetInteger { vrs, .. } => Response::Integers(inst.get_integer(&vrs)?),
        Request::GetBoolean { vrs, .. } => Response::Booleans(inst.get_boolean(&vrs)?),
        Request::GetString { vrs, .. } => Response::Strings(inst.get_string(&vrs)?),
        Request::SetReal { vrs, values, .. } => {
            inst.set_real(&vrs, &values)?;
            Response::Done
        }
        Request::SetInteger { vrs, values, .. } => {
            inst.set_integer(&vrs, &values)?;
            Response::Done
        }
        Request::SetBoolean { vrs, values, .. } => {
            inst.set_boolean(&vrs, &values)?;
            Response::Done
        }
        Request::SetString { vrs, values, .. } => {
            let values: Vec<&str> = values.iter().map(String::as_str).collect();
            inst.set_string(&vrs, &values)?;
            Response::Done
        }
        Request::Open { .. }
        | Request::Instantiate { .. }
        | Request::Free { .. }
        | Request::Deferred(_) => {
            return Err(FmuError::Remote {
                message: "protocol: not an instance call".into(),
            });
        }
    })
}
