//! "Dahlquist": `x' = -k x + u`, a test model with a variable of every type and causality,
//! and knobs to make it refuse, fail, discard and panic.

use std::f64::consts::PI;

use fmi2_export::{
    BaseUnit, Declaration, DeclarationBuilder, InstanceContext, Logger, Model, ModelError,
    StepError,
};

pub const METHOD_EXACT: i32 = 1;
#[allow(dead_code)] // unused by the cdylib example
pub const METHOD_EULER: i32 = 2;

#[derive(Clone, Debug, PartialEq)]
pub struct Dahlquist {
    pub k: f64,
    pub x0: f64,
    pub gain: f64,
    pub u: f64,
    pub u_bounded: f64,
    pub x: f64,
    pub steps: i32,
    pub panic_at_step: i32,
    pub request_discard: bool,
    pub method: i32,
    pub label: String,
    pub resource_dir: String,
}

impl Dahlquist {
    fn status(&self) -> String {
        format!("{}: step {}", self.label, self.steps)
    }
}

fn build() -> Declaration<Dahlquist> {
    let mut b = DeclarationBuilder::<Dahlquist>::new("Dahlquist", "Dahlquist");
    b.description("x' = -k x + u, a test model for fmi2-export <all types>")
        .generation_tool("fmi2-export tests")
        .unit_with(
            "m",
            BaseUnit {
                m: 1,
                ..Default::default()
            },
            &[("mm", 1000.0)],
        )
        .unit_with(
            "m/s",
            BaseUnit {
                m: 1,
                s: -1,
                ..Default::default()
            },
            &[("km/h", 3.6)],
        )
        .unit_with(
            "1/s",
            BaseUnit {
                s: -1,
                ..Default::default()
            },
            &[],
        )
        .unit_with(
            "s",
            BaseUnit {
                s: 1,
                ..Default::default()
            },
            &[],
        )
        .unit_with(
            "rad",
            BaseUnit {
                rad: 1,
                ..Default::default()
            },
            &[("deg", 180.0 / PI)],
        )
        .enumeration(
            "Method",
            Some("integration method"),
            &[("exact", "exact exponential"), ("euler", "explicit Euler")],
        )
        .log_category("logModel", "Dahlquist's own debug messages")
        .default_experiment(0.0, 10.0, 0.01);
    b.real("k", |m| m.k)
        .parameter()
        .start(1.0)
        .unit("1/s")
        .description("decay rate; exit_initialization refuses k < 0")
        .setter(|m, v| {
            m.k = v;
            Ok(())
        });
    b.real("x0", |m| m.x0)
        .parameter()
        .start(1.0)
        .unit("m")
        .setter(|m, v| {
            m.x0 = v;
            Ok(())
        });
    b.real("gain", |m| m.gain)
        .tunable_parameter()
        .start(2.0)
        .description("y = gain x")
        .setter(|m, v| {
            m.gain = v;
            Ok(())
        });
    b.real("u", |m| m.u)
        .input()
        .start(0.0)
        .unit("m/s")
        .description("forcing; NaN makes do_step fail")
        .setter(|m, v| {
            m.u = v;
            Ok(())
        });
    b.real("u_bounded", |m| m.u_bounded)
        .input()
        .start(0.0)
        .min(-10.0)
        .max(10.0)
        .unit("m/s")
        .display_unit("km/h")
        .setter(|m, v| {
            m.u_bounded = v;
            Ok(())
        });
    b.real("x", |m| m.x)
        .output()
        .unit("m")
        .display_unit("mm")
        .description("state");
    b.real("y", |m| m.gain * m.x).output().unit("m");
    b.real("angle", |m| m.x)
        .output()
        .unit("rad")
        .display_unit("deg");
    b.real("time_constant", |m| 1.0 / m.k)
        .calculated_parameter()
        .unit("s");
    b.integer("steps", |m| m.steps).output();
    b.integer("panic_at_step", |m| m.panic_at_step)
        .tunable_parameter()
        .start(-1)
        .description("do_step panics when steps reaches this")
        .setter(|m, v| {
            m.panic_at_step = v;
            Ok(())
        });
    b.integer("model_version", |_| 3)
        .output()
        .constant()
        .start(3);
    b.boolean("request_discard", |m| m.request_discard)
        .input()
        .start(false)
        .setter(|m, v| {
            m.request_discard = v;
            Ok(())
        });
    b.boolean("positive", |m| m.x > 0.0).output();
    b.string("label", |m| m.label.clone())
        .parameter()
        .start("dahlquist")
        .description("refused if it contains '!'")
        .setter(|m, v| {
            if v.contains('!') {
                return Err("no '!' allowed".into());
            }
            m.label = v.to_string();
            Ok(())
        });
    b.string("status", Dahlquist::status).output();
    b.string("resource_dir", |m| m.resource_dir.clone())
        .output();
    b.enumeration_var("method", "Method", |m| m.method)
        .parameter()
        .start(METHOD_EXACT)
        .setter(|m, v| {
            m.method = v;
            Ok(())
        });
    b.enumeration_var("method_used", "Method", |m| m.method)
        .output();
    b.build().unwrap_or_else(|e| panic!("{e}"))
}

impl Model for Dahlquist {
    fn declaration() -> Result<Declaration<Self>, String> {
        Ok(build())
    }

    fn usage_html() -> &'static str {
        "<p id=\"usage\">Set <code>k</code>, step, read <code>x</code>.</p>"
    }

    fn new(ctx: &InstanceContext<'_>) -> Result<Self, ModelError> {
        ctx.logger.debug("logModel", "creating Dahlquist");
        Ok(Dahlquist {
            // Overwritten by the start values.
            k: f64::NAN,
            x0: f64::NAN,
            gain: f64::NAN,
            u: f64::NAN,
            u_bounded: f64::NAN,
            x: 0.0,
            steps: 0,
            panic_at_step: 0,
            request_discard: true,
            method: 0,
            label: String::new(),
            resource_dir: ctx
                .resource_dir
                .map(|p| p.to_string_lossy().into_owned())
                .unwrap_or_default(),
        })
    }

    fn exit_initialization(&mut self, log: &Logger) -> Result<(), ModelError> {
        if self.k < 0.0 {
            return Err(ModelError::invalid("k", self.k, "must be >= 0"));
        }
        self.x = self.x0;
        log.debug("logModel", "initialized");
        Ok(())
    }

    fn do_step(&mut self, _t: f64, h: f64, _log: &Logger) -> Result<(), StepError> {
        if self.u.is_nan() {
            return Err(StepError::Error("input 'u' is NaN".into()));
        }
        if self.request_discard {
            return Err(StepError::Discard(
                "discard requested by 'request_discard'".into(),
            ));
        }
        if self.steps == self.panic_at_step {
            panic!("test panic at step {}", self.steps);
        }
        let f = self.u + self.u_bounded;
        self.x = match self.method {
            METHOD_EXACT if self.k > 0.0 => {
                let e = (-self.k * h).exp();
                self.x * e + f * (1.0 - e) / self.k
            }
            METHOD_EXACT => self.x + f * h,
            _ => self.x + h * (-self.k * self.x + f),
        };
        self.steps += 1;
        Ok(())
    }

    fn save_state(&self) -> Result<Vec<u8>, ModelError> {
        let mut b = vec![1u8]; // the model's own format version
        for v in [self.k, self.x0, self.gain, self.u, self.u_bounded, self.x] {
            b.extend_from_slice(&v.to_le_bytes());
        }
        for v in [self.steps, self.panic_at_step, self.method] {
            b.extend_from_slice(&v.to_le_bytes());
        }
        b.push(u8::from(self.request_discard));
        b.extend_from_slice(&(self.label.len() as u32).to_le_bytes());
        b.extend_from_slice(self.label.as_bytes());
        Ok(b)
    }

    fn load_state(&mut self, bytes: &[u8]) -> Result<(), ModelError> {
        let bad = || ModelError::State("Dahlquist state: truncated or malformed".to_string());
        if bytes.first() != Some(&1) {
            return Err(ModelError::State("Dahlquist state: unknown version".into()));
        }
        let mut pos = 1;
        let mut take = |n: usize| -> Result<&[u8], ModelError> {
            let s = bytes.get(pos..pos + n).ok_or_else(bad)?;
            pos += n;
            Ok(s)
        };
        let mut f = [0.0; 6];
        for v in &mut f {
            *v = f64::from_le_bytes(take(8)?.try_into().map_err(|_| bad())?);
        }
        let mut i = [0i32; 3];
        for v in &mut i {
            *v = i32::from_le_bytes(take(4)?.try_into().map_err(|_| bad())?);
        }
        let request_discard = take(1)?[0] != 0;
        let n = u32::from_le_bytes(take(4)?.try_into().map_err(|_| bad())?) as usize;
        let label = String::from_utf8(take(n)?.to_vec()).map_err(|_| bad())?;
        [self.k, self.x0, self.gain, self.u, self.u_bounded, self.x] = f;
        [self.steps, self.panic_at_step, self.method] = i;
        self.request_discard = request_discard;
        self.label = label;
        Ok(())
    }
}
