//! Recorded QPs of the two layers and their replay (docs/design.md §12.3).
//!
//! A [`QpSequence`] is what one QP of the controller (the attitude layer's, or one axis of the
//! torque layer's) was built from, plus the data `P`, `q`, `b` of the steps recorded from a
//! closed loop. [`QpReplay`] solves such a sequence in order on two fresh copies of the QP: the
//! controller's own solve (the fast path hot-started from the previous replayed step, with
//! Clarabel as its fallback) and Clarabel alone. The replay test
//! (`fmu/controller/tests/qp_replay.rs`) compares them on the committed recording.

use super::TwoLayerMpc;
use super::qp::{FastRow, Qp, accurate_settings, settings};
use crate::controller::{ControllerError, SolveStatus};
use clarabel::algebra::CscMatrix;
use serde::{Deserialize, Serialize};

/// A CSC matrix as plain vectors (serialisable).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Csc {
    pub m: usize,
    pub n: usize,
    pub colptr: Vec<usize>,
    pub rowval: Vec<usize>,
    pub nzval: Vec<f64>,
}

impl Csc {
    fn of(a: &CscMatrix<f64>) -> Self {
        Self {
            m: a.m,
            n: a.n,
            colptr: a.colptr.clone(),
            rowval: a.rowval.clone(),
            nzval: a.nzval.clone(),
        }
    }

    fn to_clarabel(&self) -> Result<CscMatrix<f64>, String> {
        let nnz = self.nzval.len();
        let ok = self.colptr.len() == self.n + 1
            && self.colptr.first() == Some(&0)
            && self.colptr.last() == Some(&nnz)
            && self.colptr.windows(2).all(|w| w[0] <= w[1])
            && self.rowval.len() == nnz
            && self.rowval.iter().all(|&r| r < self.m);
        if !ok {
            return Err("malformed CSC matrix".into());
        }
        Ok(CscMatrix::new(
            self.m,
            self.n,
            self.colptr.clone(),
            self.rowval.clone(),
            self.nzval.clone(),
        ))
    }

    /// Row `i` of the matrix, dense.
    pub fn row(&self, i: usize) -> Vec<f64> {
        let mut r = vec![0.0; self.n];
        for (j, v) in r.iter_mut().enumerate() {
            for k in self.colptr[j]..self.colptr[j + 1] {
                if self.rowval[k] == i {
                    *v = self.nzval[k];
                }
            }
        }
        r
    }
}

/// One fast-path row (see `qp::FastRow`): `a'z <= b[upper]`, `-a'z <= b[lower]`, the slack
/// column of a soft row.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct FastRowSpec {
    pub upper: usize,
    pub lower: Option<usize>,
    pub slack: Option<usize>,
}

/// The data of one recorded step: the values of `P` in its pattern (empty: as the previous
/// step, for the torque layer's constant `P`), `q` and `b`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct QpStep {
    pub p: Vec<f64>,
    pub q: Vec<f64>,
    pub b: Vec<f64>,
}

/// One QP of the controller and the steps recorded of it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct QpSequence {
    /// `attitude`, `torque roll`, `torque pitch`, `torque yaw`, with the scenario.
    pub name: String,
    pub max_iter: u32,
    /// `P`'s upper-triangle pattern (its values are those of the first step) and `A`.
    pub p: Csc,
    pub a: Csc,
    /// The fast path's variables (leading `nf`) and rows; `None`: Clarabel alone.
    pub fast: Option<(usize, Vec<FastRowSpec>)>,
    pub steps: Vec<QpStep>,
}

impl QpSequence {
    fn of(name: String, qp: &Qp) -> Self {
        let st = qp.structure();
        Self {
            name,
            max_iter: st.max_iter,
            p: Csc::of(st.p),
            a: Csc::of(st.a),
            fast: st.fast.map(|(nf, rows)| {
                (
                    nf,
                    rows.iter()
                        .map(|r| FastRowSpec {
                            upper: r.upper,
                            lower: r.lower,
                            slack: r.slack,
                        })
                        .collect(),
                )
            }),
            steps: Vec::new(),
        }
    }

    fn push(&mut self, qp: &Qp) {
        // `P` as the replay will hold it: the last step that carried one, else the pattern's.
        let current = self
            .steps
            .iter()
            .rev()
            .find(|s| !s.p.is_empty())
            .map_or(&self.p.nzval, |s| &s.p);
        let p = if *current == qp.p {
            Vec::new()
        } else {
            qp.p.clone()
        };
        self.steps.push(QpStep {
            p,
            q: qp.q.clone(),
            b: qp.b.clone(),
        });
    }

    /// Number of variables and of rows of `A z <= b`.
    pub fn dims(&self) -> (usize, usize) {
        (self.p.n, self.a.m)
    }
}

impl TwoLayerMpc {
    /// Empty sequences for this controller's four QPs (attitude, torque roll, pitch, yaw),
    /// named with `tag` (a scenario, say); fill them with [`Self::record_qps`] after steps.
    pub fn qp_sequences(&self, tag: &str) -> Vec<QpSequence> {
        let mut v = vec![QpSequence::of(format!("attitude {tag}"), self.att.qp())];
        for (ax, name) in ["roll", "pitch", "yaw"].iter().enumerate() {
            v.push(QpSequence::of(
                format!("torque {name} {tag}"),
                self.tq.axis_qp(ax),
            ));
        }
        v
    }

    /// Appends the QPs of the last step (their data as solved) to `seq`, made by
    /// [`Self::qp_sequences`]: `attitude` when `layers.0`, the three torque axes when `layers.1`.
    pub fn record_qps(&self, seq: &mut [QpSequence], layers: (bool, bool)) {
        if seq.len() != 4 {
            return;
        }
        if layers.0 {
            seq[0].push(self.att.qp());
        }
        if layers.1 {
            for ax in 0..3 {
                seq[1 + ax].push(self.tq.axis_qp(ax));
            }
        }
    }
}

/// The outcome of one replayed step.
#[derive(Clone, Debug, PartialEq)]
pub struct ReplayStep {
    /// The controller's solve: its status, the solution (all variables, slacks included),
    /// and whether the fast path certified it (`false`: Clarabel, the fallback, solved it).
    pub status: SolveStatus,
    pub x: Vec<f64>,
    pub fast: bool,
    /// The fast path's row multipliers when it certified the step.
    pub y: Option<Vec<f64>>,
    /// Clarabel alone on the same step.
    pub clarabel_status: SolveStatus,
    pub clarabel_x: Vec<f64>,
}

/// Two fresh copies of a sequence's QP: the controller's solve and Clarabel alone (to 1e-12).
pub struct QpReplay {
    both: Qp,
    clarabel: Qp,
    p_now: Vec<f64>,
}

impl QpReplay {
    pub fn new(seq: &QpSequence) -> Result<Self, ControllerError> {
        let bad = |msg: String| ControllerError::Config(format!("{}: {msg}", seq.name));
        let p = seq.p.to_clarabel().map_err(bad)?;
        let a = seq.a.to_clarabel().map_err(bad)?;
        let (n, m) = seq.dims();
        if p.n != n || p.m != n || a.n != n {
            return Err(bad(format!("P is {}x{}, A is {}x{}", p.m, p.n, a.m, a.n)));
        }
        let rows: Option<(usize, Vec<FastRow>)> = seq.fast.as_ref().map(|(nf, rows)| {
            (
                *nf,
                rows.iter()
                    .map(|r| FastRow {
                        upper: r.upper,
                        lower: r.lower,
                        slack: r.slack,
                    })
                    .collect(),
            )
        });
        let first = seq
            .steps
            .first()
            .ok_or_else(|| bad("no recorded step".into()))?;
        if first.q.len() != n || first.b.len() != m {
            return Err(bad("first step's q or b has the wrong length".into()));
        }
        let build = |fast: Option<(usize, &[FastRow])>, settings| {
            Qp::with_settings(
                "replay",
                p.clone(),
                first.q.clone(),
                a.clone(),
                first.b.clone(),
                fast,
                settings,
            )
        };
        // The reference: Clarabel alone, to 1e-12 (`qp::accurate_settings`).
        let accurate = accurate_settings(seq.max_iter);
        Ok(Self {
            both: build(
                rows.as_ref().map(|(nf, r)| (*nf, r.as_slice())),
                settings(seq.max_iter),
            )?,
            clarabel: build(None, accurate)?,
            p_now: seq.p.nzval.clone(),
        })
    }

    /// Solves one step (in sequence order: the fast path starts from the active set of the
    /// previous step it certified, as in the closed loop).
    pub fn step(&mut self, step: &QpStep) -> Result<ReplayStep, ControllerError> {
        let update_p = !step.p.is_empty();
        if update_p {
            if step.p.len() != self.p_now.len() {
                return Err(ControllerError::Config("P values: wrong length".into()));
            }
            self.p_now.clone_from(&step.p);
        }
        if step.q.len() != self.both.q.len() || step.b.len() != self.both.b.len() {
            return Err(ControllerError::Config("q or b: wrong length".into()));
        }
        for qp in [&mut self.both, &mut self.clarabel] {
            qp.p.clone_from(&self.p_now);
            qp.q.clone_from(&step.q);
            qp.b.clone_from(&step.b);
        }
        let st = self.both.solve(true);
        let cl = self.clarabel.solve(true);
        let fast = st.fallbacks == 0 && st.status != SolveStatus::Failed;
        Ok(ReplayStep {
            status: st.status,
            x: self.both.x.clone(),
            fast,
            y: fast
                .then(|| self.both.fast_multipliers().map(<[f64]>::to_vec))
                .flatten(),
            clarabel_status: cl.status,
            clarabel_x: self.clarabel.x.clone(),
        })
    }
}
