//! `harness`: the co-simulation harness of the quadcopter study (see `harness --help`).
//!
//! Without a command: package the FMUs if missing or stale, run docs/design.md §7 scenarios 1 and 2
//! through them for mpc, mpc_dob, pid and lqr (default tuning) and mpc (paper tuning), print the
//! comparison with the paper's Table 3 and write `results/`. Only this file prints; every error
//! is one line naming the FMU, the call and the time, with a non-zero exit.

use std::io::{IsTerminal, Write};
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Duration;

use clap::{Args, Parser, Subcommand};
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use rayon::prelude::*;

use fmi2_import::fmu::{Fmu, KEEP_RECORDS, LogCounts, LogFile, LogOptions};
use fmi2_import::input::InputTable;
use fmi2_import::isolate::{AnyFmu, IsolateOptions};
use fmi2_import::master::{End, Master, Recording, RunOptions};
use fmi2_import::simulate::{self, SimEnd, SimulateOptions};
use fmi2_import::system::{Literal, System, VarRef};
use fmi2_import::table::{CsvStream, RowSink};
use harness::package::{self, PackageOptions};
use harness::scenario::{self, Scenario};
use harness::study::{self, RunSpec, StudyFailure, StudyFmus, StudyRun};
use harness::{bench, sweep};
use harness::{readme, scorecard};
use std::sync::Arc;

/// `--fmu-dir` of the commands that run the study's FMUs (the default study, study, sweep,
/// bench): each has it as its own field `fmu_dir`, resolved by [`study_fmus`].
const FMU_DIR_HELP: &str = "Folder with QuadController.fmu and Quadcopter.fmu (default: \
    target/fmu of the workspace, packaged first when missing or stale).";

#[derive(Parser, Debug)]
#[command(
    name = "harness",
    version,
    about = "FMI 2.0 co-simulation harness of the two-layer MPC quadcopter study",
    long_about = "FMI 2.0 co-simulation harness of the two-layer MPC quadcopter study.\n\n\
        Without a command: package the FMUs if missing or stale, run docs/design.md §7 scenarios 1 and 2 \
        through them (mpc, mpc_dob, pid, lqr with the default tuning, mpc with the paper tuning), \
        print the comparison with the paper's Table 3 and write results/ (CSV per run, \
        summary.json, figures)."
)]
struct Cli {
    #[command(subcommand)]
    command: Option<Cmd>,
    /// No progress bars or notes (errors are still printed).
    #[arg(long, short, global = true)]
    quiet: bool,
    // The default study's (a command that uses FMUs takes its own --fmu-dir).
    #[arg(long, value_name = "DIR", help = FMU_DIR_HELP)]
    fmu_dir: Option<PathBuf>,
    /// Output folder of the default study.
    #[arg(long, default_value = "results", value_name = "DIR")]
    out: PathBuf,
    /// With the default study: also rewrite the results section of README.md from it and copy
    /// the figures it shows into docs/figures/.
    #[arg(long)]
    update_readme: bool,
}

#[derive(Subcommand, Debug)]
enum Cmd {
    /// Run the study through the FMUs: a table (or JSON lines) of the docs/design.md §7 metrics.
    Study(StudyArgs),
    /// Simulate one FMU alone, like `fmpy simulate`; CSV to --output or stdout.
    Simulate(SimulateArgs),
    /// Run a system of coupled FMUs from a TOML file; CSV to --output or stdout.
    Run(RunArgs),
    /// Model info, capabilities, default experiment and variables of an FMU.
    Info {
        /// The .fmu file.
        fmu: PathBuf,
    },
    /// Monte Carlo over wind and model mismatch, on all cores.
    Sweep(SweepArgs),
    /// Build the two FMUs in release and write target/fmu/*.fmu.
    Package {
        /// Fail if the win64 cross toolchain is missing instead of packaging linux64 only.
        #[arg(long)]
        require_win64: bool,
        /// Show cargo's output.
        #[arg(long)]
        verbose: bool,
    },
    /// The master's overhead per step: harness vs raw fmi2 calls vs fmpy, on the study system.
    Bench(BenchArgs),
    /// The FMU process of --isolate (started by the harness itself, not by hand): serves one
    /// FMU over the Unix socket SOCKET.
    #[command(hide = true)]
    FmuServer { socket: PathBuf },
}

/// The subcommand the harness re-runs itself with for `--isolate`.
const FMU_SERVER: &str = "fmu-server";

#[derive(Args, Debug)]
struct IsolateArgs {
    /// Run each FMU in its own process: a crash or a hang of its binary is a clean error, the
    /// rows so far are kept (docs/fmi.md, "Isolated FMUs").
    #[arg(long)]
    isolate: bool,
    /// With --isolate: the longest wait for an FMU process to start or to answer one call (s);
    /// then it is killed and the run fails.
    #[arg(long, value_name = "S", default_value_t = 60.0, requires = "isolate")]
    isolate_timeout: f64,
}

impl IsolateArgs {
    fn options(&self) -> Result<Option<IsolateOptions>, String> {
        if !self.isolate {
            return Ok(None);
        }
        let t = self.isolate_timeout;
        if !(t.is_finite() && t > 0.0 && t <= 1e6) {
            return Err(format!(
                "--isolate-timeout {t}: expected a time in seconds above 0 and at most 1e6"
            ));
        }
        IsolateOptions::current_exe(FMU_SERVER, Duration::from_secs_f64(t)).map(Some)
    }
}

#[derive(Args, Debug)]
struct LogArgs {
    /// Every log message of the FMUs to FILE as it arrives [default with --output:
    /// OUTPUT.log], created at the first message.
    #[arg(long, value_name = "FILE")]
    log: Option<PathBuf>,
    /// Log messages kept in memory per FMU; beyond, the oldest are dropped (and counted).
    #[arg(long, value_name = "N", default_value_t = KEEP_RECORDS)]
    log_keep: usize,
}

impl LogArgs {
    fn options(&self, output: Option<&Path>) -> LogOptions {
        let file = self.log.clone().or_else(|| {
            output.map(|p| {
                let mut s = p.as_os_str().to_owned();
                s.push(".log");
                PathBuf::from(s)
            })
        });
        LogOptions {
            keep_records: self.log_keep,
            file: file.as_deref().map(LogFile::new),
            ..LogOptions::default()
        }
    }
}

/// After a run: the log messages the cap dropped from memory, per FMU; an error if the log
/// file could not be written.
fn log_report(cli: &Cli, log: &LogOptions, counts: &[(String, LogCounts)]) -> Result<(), String> {
    for (unit, c) in counts.iter().filter(|(_, c)| c.dropped > 0) {
        let kept = match &log.file {
            Some(f) => format!("; every message is in {}", f.path().display()),
            None => String::new(),
        };
        note(
            cli,
            &format!(
                "{unit}: {} of {} log messages dropped from memory (--log-keep {}){kept}",
                c.dropped, c.total, log.keep_records
            ),
        );
    }
    match &log.file {
        Some(f) => f.finish().map(|_| ()).map_err(|e| format!("log file: {e}")),
        None => Ok(()),
    }
}

/// Ctrl-C writes out the rows so far and removes the FMUs' extraction folders (exiting skips
/// their destructors) before the harness exits (status 130).
fn flush_on_interrupt(
    cli: &Cli,
    stream: &CsvStream,
    what: String,
    folders: Vec<PathBuf>,
) -> Result<(), String> {
    let stream = stream.clone();
    let quiet = cli.quiet;
    ctrlc::set_handler(move || {
        let n = stream.flush();
        for f in &folders {
            let _ = std::fs::remove_dir_all(f);
        }
        if !quiet {
            eprintln!("harness: interrupted: {n} rows written to {what}");
        }
        std::process::exit(130);
    })
    .map_err(|e| format!("cannot install the Ctrl-C handler: {e}"))
}

#[derive(Args, Debug)]
struct StudyArgs {
    /// Scenario files (docs/scenarios.md); without them and without --suite, the paper's two
    /// scenarios (harness/scenarios/paper_1.toml and paper_2.toml).
    #[arg(value_name = "SCENARIO.toml")]
    files: Vec<PathBuf>,
    /// Every scenario of the catalogue (harness/scenarios/), with its scorecard.
    #[arg(long, conflicts_with = "files")]
    suite: bool,
    /// Only the paper's scenario 1 (drag) or 2 (drag + gust).
    #[arg(long, conflicts_with_all = ["files", "suite"])]
    scenario: Option<u32>,
    /// Controllers (comma-separated or repeated); default: the scenario's, else all.
    #[arg(long, value_delimiter = ',', num_args = 1..)]
    controller: Vec<String>,
    /// default, paper or tracking; default: the scenario's (default).
    #[arg(long)]
    tuning: Option<String>,
    /// FMU.NAME=VALUE (FMU: controller or plant), repeatable: applied after the scenario's
    /// values; the start position still follows the waypoints (docs/scenarios.md §6), but a
    /// plant mass set here leaves the controller's T_prev0 (use the scenario's
    /// `vehicle.mass_factor`, or set controller.T_prev0 too).
    #[arg(long = "set", value_name = "FMU.NAME=VALUE", num_args = 1..)]
    set: Vec<String>,
    /// One JSON object per line (docs/metrics.md, "JSON lines") instead of the table.
    #[arg(long)]
    json: bool,
    /// Also write the CSVs, summary.json and figures (and with --suite the scorecard) into
    /// this folder (default with --suite: results/suite).
    #[arg(long, value_name = "DIR")]
    out: Option<PathBuf>,
    /// Which figures go into --out: all (per scenario and per run), scenarios (Fig. 3 and the
    /// error plot per scenario) or none; default all, scenarios with --suite.
    #[arg(long, value_name = "WHICH")]
    figures: Option<String>,
    #[arg(long, value_name = "DIR", help = FMU_DIR_HELP)]
    fmu_dir: Option<PathBuf>,
    /// With --suite: also rewrite the suite section of README.md (the scorecard, the wall time)
    /// and copy scorecard.png into docs/figures/.
    #[arg(long, requires = "suite")]
    update_readme: bool,
    #[command(flatten)]
    isolate: IsolateArgs,
}

#[derive(Args, Debug)]
struct SimulateArgs {
    /// The .fmu file.
    fmu: PathBuf,
    /// Start time (s); default: the DefaultExperiment's, else 0.
    #[arg(long)]
    start_time: Option<f64>,
    /// Stop time (s); default: the DefaultExperiment's, else start + 1.
    #[arg(long)]
    stop_time: Option<f64>,
    /// Time between recorded rows (s), as fmpy's; default: --step-size if given, else the
    /// DefaultExperiment's stepSize (doubled while there would be more than 1000 rows).
    #[arg(long)]
    output_interval: Option<f64>,
    /// Communication step size (s); default: the output interval, as fmpy steps. The output
    /// interval must be a whole multiple of it.
    #[arg(long)]
    step_size: Option<f64>,
    /// NAME=VALUE, repeatable (also several after one flag); enumerations by item name or number.
    #[arg(long = "start-value", value_name = "NAME=VALUE", num_args = 1..)]
    start_value: Vec<String>,
    /// NAME VALUE pairs, as fmpy's --start-values (a name may not also be given by --start-value).
    #[arg(
        long = "start-values",
        value_names = ["NAME", "VALUE"],
        num_args = 1..,
        allow_negative_numbers = true
    )]
    start_values: Vec<String>,
    /// The variables to record (as fmpy's, recorded in the FMU's order); default: the outputs.
    #[arg(long, value_name = "NAME", num_args = 1..)]
    output_variables: Vec<String>,
    /// Input signals: a CSV file in fmpy's format (first column "time", then input names).
    #[arg(long, value_name = "FILE")]
    input_file: Option<PathBuf>,
    /// CSV file (fmpy's format), written as the rows come; stdout if omitted.
    #[arg(long, short)]
    output: Option<PathBuf>,
    #[command(flatten)]
    isolate: IsolateArgs,
    #[command(flatten)]
    log: LogArgs,
}

#[derive(Args, Debug)]
struct RunArgs {
    /// The system file (TOML; see harness/src/system.rs).
    system: PathBuf,
    /// Override the algorithm: gauss-seidel or jacobi.
    #[arg(long)]
    algorithm: Option<String>,
    /// fmu.NAME=VALUE, repeatable.
    #[arg(long = "set", value_name = "FMU.NAME=VALUE", num_args = 1..)]
    set: Vec<String>,
    /// CSV file (fmpy's format), written as the rows come; stdout if omitted.
    #[arg(long, short)]
    output: Option<PathBuf>,
    #[command(flatten)]
    isolate: IsolateArgs,
    #[command(flatten)]
    log: LogArgs,
}

#[derive(Args, Debug)]
struct SweepArgs {
    /// The sweep definition (TOML, docs/sweeps.md §2) [default: harness/sweeps/default.toml].
    /// Each option below overrides the file's value of the same name.
    #[arg(long, value_name = "FILE")]
    definition: Option<PathBuf>,
    /// Number of drawn conditions (each flown by every controller).
    #[arg(long, value_name = "N", allow_negative_numbers = true)]
    runs: Option<i128>,
    /// Seed of the generator (docs/sweeps.md §3), 0 to 2^64 - 1.
    #[arg(long, value_name = "S", allow_negative_numbers = true)]
    seed: Option<i128>,
    /// Comma-separated controllers.
    #[arg(long, value_name = "LIST")]
    controllers: Option<String>,
    /// default, paper or tracking.
    #[arg(long)]
    tuning: Option<String>,
    /// Length of each run (s).
    #[arg(long, value_name = "S", allow_negative_numbers = true)]
    stop_time: Option<f64>,
    /// Half-width of the model-mismatch factors (mismatch.half_width).
    #[arg(long, value_name = "M", allow_negative_numbers = true)]
    mismatch: Option<f64>,
    /// Comma-separated wind models to draw from: none, gust, dryden (wind.models).
    #[arg(long, value_name = "LIST")]
    wind: Option<String>,
    /// Worker threads, each with its own FMUs [default: the number of cores].
    #[arg(long, value_name = "N", allow_negative_numbers = true)]
    workers: Option<i64>,
    /// The per-run CSV (docs/sweeps.md §4), one row appended as each run finishes.
    #[arg(long, default_value = "results/sweep.csv", value_name = "FILE")]
    out: PathBuf,
    /// Keep the runs already in --out and run only the others (docs/sweeps.md §5).
    #[arg(long)]
    resume: bool,
    /// Print the drawn conditions as JSON lines and exit (runs nothing, needs no FMU).
    #[arg(long)]
    list_conditions: bool,
    #[arg(long, value_name = "DIR", help = FMU_DIR_HELP)]
    fmu_dir: Option<PathBuf>,
}

#[derive(Args, Debug)]
struct BenchArgs {
    /// Comma-separated controllers (lqr is cheap, so the master's share shows).
    #[arg(long, default_value = "lqr,mpc", value_delimiter = ',')]
    controllers: Vec<String>,
    /// Repetitions per figure; the fastest counts.
    #[arg(long, default_value_t = 3)]
    repeat: usize,
    #[arg(long, default_value_t = study::DURATION)]
    stop_time: f64,
    #[arg(long, value_name = "DIR", help = FMU_DIR_HELP)]
    fmu_dir: Option<PathBuf>,
    /// Only the whole-process figures: a 10 s mpc study (with its breakdown) and the plant's
    /// 20 000 steps + CSV against fmpy's simulate_fmu + write_csv.
    #[arg(long)]
    process_only: bool,
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    match real_main(&cli) {
        Ok(code) => code,
        Err(e) => {
            eprintln!("harness: error: {e}");
            ExitCode::FAILURE
        }
    }
}

fn real_main(cli: &Cli) -> Result<ExitCode, String> {
    if cli.fmu_dir.is_some() && cli.command.is_some() {
        return Err(
            "--fmu-dir before a command is the default study's: give it after the \
            command (harness study --fmu-dir DIR)"
                .into(),
        );
    }
    match &cli.command {
        None => default_study(cli),
        Some(Cmd::Study(a)) => study_cmd(cli, a),
        Some(Cmd::Simulate(a)) => simulate_cmd(cli, a),
        Some(Cmd::Run(a)) => run_cmd(cli, a),
        Some(Cmd::Info { fmu }) => {
            let f = Fmu::open(fmu).map_err(|e| e.to_string())?;
            fmu_warnings(cli, f.path(), f.warnings());
            print!("{}", simulate::info_text(&f));
            Ok(ExitCode::SUCCESS)
        }
        Some(Cmd::Sweep(a)) => sweep_cmd(cli, a),
        Some(Cmd::Package {
            require_win64,
            verbose,
        }) => {
            let report = package_fmus(cli, *require_win64, *verbose)?;
            for p in &report.written {
                println!("{}", p.display());
            }
            Ok(ExitCode::SUCCESS)
        }
        Some(Cmd::Bench(a)) => bench_cmd(cli, a),
        Some(Cmd::FmuServer { socket }) => {
            fmi2_import::isolate::serve(socket).map(|()| ExitCode::SUCCESS)
        }
    }
}

// ---- progress -------------------------------------------------------------------------------

fn bar(cli: &Cli, len: u64, what: &str) -> ProgressBar {
    if cli.quiet || !std::io::stderr().is_terminal() {
        return ProgressBar::hidden();
    }
    let b = ProgressBar::with_draw_target(Some(len), ProgressDrawTarget::stderr());
    b.set_style(
        ProgressStyle::with_template("{msg} [{bar:40}] {percent:>3}% {elapsed_precise} eta {eta}")
            .expect("a valid template")
            .progress_chars("=> "),
    );
    b.set_message(what.to_string());
    b
}

fn spinner(cli: &Cli, what: &str) -> ProgressBar {
    if cli.quiet || !std::io::stderr().is_terminal() {
        return ProgressBar::hidden();
    }
    let s = ProgressBar::new_spinner();
    s.set_message(what.to_string());
    s.enable_steady_tick(Duration::from_millis(120));
    s
}

fn note(cli: &Cli, msg: &str) {
    if !cli.quiet {
        eprintln!("harness: {msg}");
    }
}

/// What the importer found wrong but worked around (docs/fmi.md 16.1), one line each.
fn fmu_warnings(cli: &Cli, path: &Path, warnings: &[String]) {
    if cli.quiet {
        return;
    }
    for w in warnings {
        eprintln!("harness: warning: {}: {w}", path.display());
    }
}

/// [`fmu_warnings`] of every FMU of a master (in-process or isolated).
fn master_warnings(cli: &Cli, master: &Master, system: &System) {
    for c in &system.components {
        if let Some(f) = master.any_fmu(&c.name) {
            fmu_warnings(cli, f.path(), f.warnings());
        }
    }
}

// ---- FMUs -----------------------------------------------------------------------------------

fn package_fmus(
    cli: &Cli,
    require_win64: bool,
    verbose: bool,
) -> Result<package::PackageReport, String> {
    let root = package::workspace_root();
    let sp = spinner(cli, "packaging the FMUs (cargo build --release)");
    let mut opts = PackageOptions::new(root);
    opts.require_win64 = require_win64;
    opts.verbose = verbose;
    let r = package::package(&opts);
    sp.finish_and_clear();
    let r = r.map_err(|e| e.to_string())?;
    if !r.win64 {
        note(
            cli,
            "the win64 cross toolchain is not installed: packaged linux64 only (scripts/test installs it)",
        );
    }
    Ok(r)
}

/// The study's FMUs: a command's `--fmu-dir` as given, else target/fmu, packaged first when
/// missing or stale.
fn study_fmus(cli: &Cli, fmu_dir: Option<&Path>) -> Result<StudyFmus, String> {
    if let Some(dir) = fmu_dir {
        return Ok(StudyFmus::in_dir(dir));
    }
    let root = package::workspace_root();
    if root.join("Cargo.toml").is_file() && package::is_stale(&root).map_err(|e| e.to_string())? {
        note(
            cli,
            "the FMUs are missing or older than their sources: packaging them",
        );
        package_fmus(cli, false, false)?;
    }
    Ok(StudyFmus::in_dir(&package::fmu_dir(&root)))
}

// ---- study ----------------------------------------------------------------------------------

type RunResult = Result<StudyRun, Box<StudyFailure>>;

/// Runs the specs on all cores, each worker with its own opened FMUs (one master per scenario
/// system and worker).
fn run_specs(
    cli: &Cli,
    fmus: &StudyFmus,
    specs: &[RunSpec],
    isolate: Option<&IsolateOptions>,
    out: Option<&Path>,
) -> Result<Vec<RunResult>, String> {
    let mut systems: Vec<(String, fmi2_import::system::System)> = Vec::new();
    for s in specs {
        if !systems.iter().any(|(n, _)| *n == s.scenario.name) {
            systems.push((
                s.scenario.name.clone(),
                study::system_for(fmus, &s.scenario),
            ));
        }
    }
    // One clear error for a broken FMU, before any worker opens its own copies; the first
    // worker to fly that scenario takes this master instead of opening the FMUs again.
    let spare = match systems.first() {
        Some((name, sys)) => {
            let m = Master::open(sys, isolate).map_err(|e| e.to_string())?;
            master_warnings(cli, &m, sys);
            std::sync::Mutex::new(Some((name.clone(), m)))
        }
        None => std::sync::Mutex::new(None),
    };
    let total: usize = specs
        .iter()
        .map(|s| (s.scenario.duration / s.scenario.step).round() as usize)
        .sum();
    let pb = bar(cli, total as u64, "study");
    let tick = |_: usize, _: usize| pb.inc(1);
    type Masters = std::collections::HashMap<String, Result<Master, String>>;
    let masters: sweep::PerThread<Masters> = sweep::PerThread::default();
    let results: Vec<RunResult> = specs
        .par_iter()
        .map(|spec| {
            masters.with(Masters::new, |pool| {
                let name = &spec.scenario.name;
                let m = pool.entry(name.clone()).or_insert_with(|| {
                    let mut spare = spare.lock().unwrap_or_else(|e| e.into_inner());
                    if spare.as_ref().is_some_and(|(n, _)| n == name)
                        && let Some((_, m)) = spare.take()
                    {
                        return Ok(m);
                    }
                    drop(spare);
                    let sys = &systems
                        .iter()
                        .find(|(n, _)| n == name)
                        .expect("built above")
                        .1;
                    Master::open(sys, isolate).map_err(|e| e.to_string())
                });
                match m {
                    Ok(m) => {
                        // The run's CSV on disk as the rows come (a crash or Ctrl-C leaves
                        // them); the results writer rewrites it at the end with the same text.
                        let stream = out.map(|d| {
                            CsvStream::new(Some(&d.join(format!("{}.csv", spec.label()))))
                        });
                        // Every log message of the run's FMUs to `LABEL.log` beside its CSV
                        // (created at the first message; memory keeps the default cap).
                        let rec = Recording {
                            sink: stream.as_ref().map(|s| s as &dyn RowSink),
                            log: LogOptions {
                                file: out.map(|d| {
                                    LogFile::new(&d.join(format!("{}.log", spec.label())))
                                }),
                                ..LogOptions::default()
                            },
                            ..Recording::default()
                        };
                        let r = study::run_with(m, spec, &[], Some(&tick), &rec);
                        if let Some(Err(e)) = rec.log.file.as_ref().map(LogFile::finish) {
                            eprintln!("harness: error: the log of {}: {e}", spec.label());
                        }
                        drop(rec);
                        if let Some(Err(e)) = stream.map(|s| s.finish(true)) {
                            eprintln!("harness: error: writing the rows of {}: {e}", spec.label());
                        }
                        r
                    }
                    Err(e) => Err(Box::new(StudyFailure {
                        spec: spec.clone(),
                        error: e.clone(),
                        table: Default::default(),
                    })),
                }
            })
        })
        .collect();
    pb.finish_and_clear();
    Ok(results)
}

/// The runs of `scenarios` for the chosen controllers and tuning, with the `--set` values.
fn specs_for(
    scenarios: &[Arc<Scenario>],
    controllers: &[String],
    tuning: Option<&str>,
    set: &[(VarRef, Literal)],
) -> Result<Vec<RunSpec>, String> {
    let only = (!controllers.is_empty()).then_some(controllers);
    let mut specs = Vec::new();
    for sc in scenarios {
        for mut spec in RunSpec::all_of(sc, only, tuning).map_err(|e| e.to_string())? {
            spec.extra = set.to_vec();
            specs.push(spec);
        }
    }
    Ok(specs)
}

/// Splits the results, writes the CSV of every failed run's rows into `out`.
fn split(results: Vec<RunResult>, out: Option<&Path>) -> (Vec<StudyRun>, Vec<StudyFailure>) {
    let mut ok = Vec::new();
    let mut failed = Vec::new();
    for r in results {
        match r {
            Ok(run) => ok.push(run),
            Err(f) => {
                if let Some(dir) = out {
                    let p = dir.join(format!("{}.csv", f.spec.label()));
                    if let Err(e) = f.table.write_csv(&p) {
                        eprintln!("harness: error: writing the rows of a failed run: {e}");
                    }
                }
                failed.push(*f);
            }
        }
    }
    (ok, failed)
}

fn finish_study(
    cli: &Cli,
    runs: &[StudyRun],
    failed: &[StudyFailure],
    out: Option<&Path>,
    json: bool,
    scorecard: bool,
    figures: study::Figures,
) -> Result<ExitCode, String> {
    if json {
        let mut stdout = std::io::stdout().lock();
        for r in runs {
            writeln!(stdout, "{}", study::json_line(r)).map_err(|e| e.to_string())?;
        }
        for f in failed {
            writeln!(stdout, "{}", study::error_line(f)).map_err(|e| e.to_string())?;
        }
    } else if scorecard {
        print!("{}", scorecard::table(&scorecard::rows(runs, failed)));
    } else {
        print!("{}", study::comparison_table(runs));
    }
    if let Some(dir) = out {
        let sp = spinner(cli, "writing results (CSV, summary.json, figures)");
        let written = study::write_results(dir, runs, figures).map_err(|e| e.to_string());
        let card = if scorecard {
            scorecard::write(dir, &scorecard::rows(runs, failed)).map_err(|e| e.to_string())
        } else {
            Ok(Vec::new())
        };
        sp.finish_and_clear();
        let n = written?.len() + card?.len();
        note(cli, &format!("wrote {n} files to {}", dir.display()));
    }
    for f in failed {
        let kept = if out.is_some() {
            format!(" ({} rows recorded before it kept)", f.table.rows.len())
        } else {
            String::new()
        };
        eprintln!("harness: error: {f}{kept}");
    }
    Ok(if failed.is_empty() {
        ExitCode::SUCCESS
    } else {
        ExitCode::FAILURE
    })
}

/// The paper's scenario files (harness/scenarios/paper_N.toml), `only` or both.
fn paper_scenarios(only: Option<u32>) -> Result<Vec<Arc<Scenario>>, String> {
    let numbers: Vec<u32> = match only {
        Some(n) if study::SCENARIOS.contains(&n) => vec![n],
        Some(n) => return Err(format!("--scenario {n}: the paper has scenarios 1 and 2")),
        None => study::SCENARIOS.to_vec(),
    };
    numbers
        .iter()
        .map(|n| {
            Scenario::from_file(&scenario::catalogue_dir().join(format!("paper_{n}.toml")))
                .map(Arc::new)
                .map_err(|e| e.to_string())
        })
        .collect()
}

fn default_study(cli: &Cli) -> Result<ExitCode, String> {
    let fmus = study_fmus(cli, cli.fmu_dir.as_deref())?;
    let scenarios = paper_scenarios(None)?;
    let mut specs = Vec::new();
    for sc in &scenarios {
        specs.extend(RunSpec::all_of(sc, None, Some("default")).map_err(|e| e.to_string())?);
        specs.push(RunSpec::of(sc.clone(), "mpc", Some("paper"), None).map_err(|e| e.to_string())?);
    }
    let results = run_specs(cli, &fmus, &specs, None, Some(&cli.out))?;
    std::fs::create_dir_all(&cli.out).map_err(|e| format!("{}: {e}", cli.out.display()))?;
    let (runs, failed) = split(results, Some(&cli.out));
    let code = finish_study(
        cli,
        &runs,
        &failed,
        Some(&cli.out),
        false,
        false,
        study::Figures::All,
    )?;
    let md = cli.out.join("RESULTS.md");
    std::fs::write(&md, readme::section(&runs, &cli.out) + "\n")
        .map_err(|e| format!("{}: {e}", md.display()))?;
    if cli.update_readme {
        if !failed.is_empty() {
            return Err("the study had errors: README.md left as it was".into());
        }
        let root = package::workspace_root();
        let written = readme::update(
            &root.join("README.md"),
            &root.join("docs/figures"),
            &runs,
            &cli.out,
        )
        .map_err(|e| e.to_string())?;
        note(
            cli,
            &format!("updated README.md and {} figures", written.len() - 1),
        );
    }
    Ok(code)
}

/// `--set FMU.NAME=VALUE` values.
fn set_values(set: &[String]) -> Result<Vec<(VarRef, Literal)>, String> {
    set.iter()
        .map(|s| {
            let (name, value) = name_value(s)?;
            let r = VarRef::parse(&name).map_err(|e| format!("--set {s}: {e}"))?;
            if r.fmu != "controller" && r.fmu != "plant" {
                return Err(format!(
                    "--set {s}: the FMU is \"controller\" or \"plant\", not \"{}\"",
                    r.fmu
                ));
            }
            Ok((r, value))
        })
        .collect()
}

fn study_cmd(cli: &Cli, a: &StudyArgs) -> Result<ExitCode, String> {
    let scenarios: Vec<Arc<Scenario>> = if a.suite {
        scenario::catalogue(&scenario::catalogue_dir())
            .map_err(|e| e.to_string())?
            .into_iter()
            .map(Arc::new)
            .collect()
    } else if !a.files.is_empty() {
        a.files
            .iter()
            .map(|f| {
                Scenario::from_file(f)
                    .map(Arc::new)
                    .map_err(|e| e.to_string())
            })
            .collect::<Result<_, _>>()?
    } else {
        paper_scenarios(a.scenario)?
    };
    let set = set_values(&a.set)?;
    let specs = specs_for(&scenarios, &a.controller, a.tuning.as_deref(), &set)?;
    let fmus = study_fmus(cli, a.fmu_dir.as_deref())?;
    let out = a
        .out
        .clone()
        .or_else(|| a.suite.then(|| PathBuf::from("results/suite")));
    if let Some(dir) = &out {
        std::fs::create_dir_all(dir).map_err(|e| format!("{}: {e}", dir.display()))?;
    }
    let figures = match a.figures.as_deref() {
        None if a.suite => study::Figures::Scenarios,
        None | Some("all") => study::Figures::All,
        Some("scenarios") => study::Figures::Scenarios,
        Some("none") => study::Figures::None,
        Some(other) => {
            return Err(format!(
                "--figures {other}: expected all, scenarios or none"
            ));
        }
    };
    let isolate = a.isolate.options()?;
    let started = std::time::Instant::now();
    let results = run_specs(cli, &fmus, &specs, isolate.as_ref(), out.as_deref())?;
    let wall = started.elapsed().as_secs_f64();
    let (runs, failed) = split(results, out.as_deref());
    let code = finish_study(
        cli,
        &runs,
        &failed,
        out.as_deref(),
        a.json,
        a.suite,
        figures,
    )?;
    if a.suite {
        note(
            cli,
            &format!(
                "the suite: {} runs in {wall:.0} s with {} worker threads",
                specs.len(),
                rayon::current_num_threads()
            ),
        );
    }
    if a.update_readme {
        if !failed.is_empty() {
            return Err("the suite had errors: README.md left as it was".into());
        }
        let dir = out
            .as_deref()
            .ok_or("--update-readme: the suite has no output folder")?;
        let root = package::workspace_root();
        let written = readme::update_suite(
            &root.join("README.md"),
            &root.join("docs/figures"),
            &scorecard::rows(&runs, &failed),
            (wall, rayon::current_num_threads()),
            dir,
        )
        .map_err(|e| e.to_string())?;
        note(
            cli,
            &format!("updated README.md and {} figure", written.len() - 1),
        );
    }
    Ok(code)
}

// ---- simulate / run / info ------------------------------------------------------------------

fn name_value(s: &str) -> Result<(String, Literal), String> {
    let (n, v) = s
        .split_once('=')
        .ok_or_else(|| format!("\"{s}\" is not NAME=VALUE"))?;
    Ok((n.trim().to_string(), Literal::Text(v.trim().to_string())))
}

/// The start values of `--start-value NAME=VALUE ...` and `--start-values NAME VALUE ...`.
fn simulate_start_values(a: &SimulateArgs) -> Result<Vec<(String, Literal)>, String> {
    let mut out: Vec<(String, Literal)> = a
        .start_value
        .iter()
        .map(|s| name_value(s))
        .collect::<Result<_, _>>()?;
    if !a.start_values.len().is_multiple_of(2) {
        return Err(format!(
            "--start-values takes NAME VALUE pairs: \"{}\" has no value",
            a.start_values[a.start_values.len() - 1]
        ));
    }
    for pair in a.start_values.chunks(2) {
        let n = pair[0].trim();
        if a.start_value
            .iter()
            .any(|s| name_value(s).is_ok_and(|(m, _)| m == n))
        {
            return Err(format!(
                "the start value of {n} is given by both --start-value and --start-values"
            ));
        }
        out.push((n.to_string(), Literal::Text(pair[1].trim().to_string())));
    }
    Ok(out)
}

fn simulate_cmd(cli: &Cli, a: &SimulateArgs) -> Result<ExitCode, String> {
    let start_values = simulate_start_values(a)?;
    let input = a
        .input_file
        .as_deref()
        .map(InputTable::read_csv)
        .transpose()
        .map_err(|e| e.to_string())?;
    let isolate = a.isolate.options()?;
    let fmu = AnyFmu::open(&a.fmu, isolate.as_ref()).map_err(|e| e.to_string())?;
    fmu_warnings(cli, fmu.path(), fmu.warnings());
    let opts = SimulateOptions {
        start: a.start_time,
        stop: a.stop_time,
        step: a.step_size,
        output_interval: a.output_interval,
        start_values,
        output_variables: a.output_variables.clone(),
        input,
    };
    // The rows go to the CSV as they come: a crash or Ctrl-C leaves those so far.
    let stream = CsvStream::new(a.output.as_deref());
    let log = a.log.options(a.output.as_deref());
    flush_on_interrupt(
        cli,
        &stream,
        output_name(a.output.as_deref()),
        vec![fmu.folder().to_path_buf()],
    )?;
    let rec = Recording {
        sink: Some(&stream),
        drop_rows: true,
        log: log.clone(),
    };
    let pb = bar(cli, 1, "simulate");
    let progress = |done: usize, total: usize| {
        pb.set_length(total as u64);
        pb.set_position(done as u64);
    };
    // A hidden bar (--quiet, stderr not a terminal) still reads the clock on every update:
    // no progress callback then (1 % of a plant simulate's time).
    let progress = (!pb.is_hidden()).then_some(&progress as fmi2_import::master::Progress);
    let res = simulate::simulate_with(&fmu, &opts, progress, &rec);
    pb.finish_and_clear();
    let name = fmu.model_name().to_string();
    match res {
        Ok(sim) => {
            if let (Some(file), false) = (&a.input_file, sim.missing_inputs.is_empty()) {
                note(
                    cli,
                    &format!(
                        "{name}: {} has no column for the input(s) {}: they keep their start values",
                        file.display(),
                        sim.missing_inputs.join(", ")
                    ),
                );
            }
            stream.finish(true)?;
            if let SimEnd::Discarded {
                at,
                last_successful_time,
                terminated,
            } = sim.end
            {
                note(
                    cli,
                    &format!(
                        "{name}: fmi2DoStep returned fmi2Discard at t = {at} s (terminated = {terminated}); stopped at the last successful time {last_successful_time} s"
                    ),
                );
            }
            log_report(cli, &log, &[(name, sim.log)])?;
            Ok(ExitCode::SUCCESS)
        }
        // No rows (a configuration error, or a failure before the first row): no CSV at all.
        Err(e) => {
            let counts = match &e {
                simulate::SimulateError::Run { log, .. } => *log,
                _ => LogCounts::default(),
            };
            let logged = log_report(cli, &log, &[(name, counts)]);
            let mut msg =
                failure_message(&e.to_string(), stream.finish(false), a.output.as_deref());
            if let Err(l) = logged {
                msg.push_str(&format!(" ({l})"));
            }
            Err(msg)
        }
    }
}

fn output_name(output: Option<&Path>) -> String {
    output.map_or("stdout".into(), |p| p.display().to_string())
}

/// The error of a failed run, with what became of its rows.
fn failure_message(error: &str, written: Result<u64, String>, output: Option<&Path>) -> String {
    match (written, output) {
        (Ok(n), Some(p)) if n > 0 => format!(
            "{error} ({n} rows before the failure written to {})",
            p.display()
        ),
        (Ok(_), _) => error.to_string(),
        (Err(w), _) => format!("{error} (and writing its rows failed: {w})"),
    }
}

fn run_cmd(cli: &Cli, a: &RunArgs) -> Result<ExitCode, String> {
    let mut system = System::from_toml_file(&a.system).map_err(|e| e.to_string())?;
    if let Some(alg) = &a.algorithm {
        system.algorithm = alg.parse()?;
    }
    let mut overrides = Vec::new();
    for s in &a.set {
        let (n, v) = name_value(s)?;
        overrides.push((VarRef::parse(&n)?, v));
    }
    let isolate = a.isolate.options()?;
    let master = Master::open(&system, isolate.as_ref()).map_err(|e| e.to_string())?;
    master_warnings(cli, &master, &system);
    let stream = CsvStream::new(a.output.as_deref());
    let log = a.log.options(a.output.as_deref());
    let folders = system
        .components
        .iter()
        .filter_map(|c| master.any_fmu(&c.name))
        .map(|f| f.folder().to_path_buf())
        .collect();
    flush_on_interrupt(cli, &stream, output_name(a.output.as_deref()), folders)?;
    let rec = Recording {
        sink: Some(&stream),
        drop_rows: true,
        log: log.clone(),
    };
    let pb = bar(cli, system.steps() as u64, "run");
    let progress = |done: usize, _: usize| pb.set_position(done as u64);
    let res = master.run_with(
        &RunOptions {
            overrides: &overrides,
            progress: Some(&progress),
            ..RunOptions::default()
        },
        &rec,
    );
    pb.finish_and_clear();
    // Even a run that failed before its first row writes the header (the columns it has).
    let written = stream.finish(true);
    match res {
        Ok(out) => {
            let rows = written?;
            if let End::Discarded {
                unit,
                at,
                last_successful_time,
                terminated,
            } = out.end
            {
                note(
                    cli,
                    &format!(
                        "{unit}: fmi2DoStep returned fmi2Discard at t = {at} s (terminated = {terminated}, last successful time {last_successful_time} s): stopped after {rows} rows"
                    ),
                );
            }
            log_report(cli, &log, &out.logs)?;
            Ok(ExitCode::SUCCESS)
        }
        Err(f) => {
            let logged = log_report(cli, &log, &f.logs);
            let mut msg = match (written, &a.output) {
                (Ok(n), Some(p)) => format!(
                    "{f} ({n} rows before the failure written to {})",
                    p.display()
                ),
                (Ok(_), None) => f.to_string(),
                (Err(e), _) => format!("{f} (and writing its rows failed: {e})"),
            };
            if let Err(l) = logged {
                msg.push_str(&format!(" ({l})"));
            }
            Err(msg)
        }
    }
}

// ---- sweep / bench --------------------------------------------------------------------------

fn sweep_cmd(cli: &Cli, a: &SweepArgs) -> Result<ExitCode, String> {
    use std::sync::atomic::{AtomicBool, Ordering};
    // docs/sweeps.md §2: the definition, then the options over it.
    let path = a
        .definition
        .clone()
        .unwrap_or_else(|| package::workspace_root().join("harness/sweeps/default.toml"));
    let overrides = sweep::Overrides {
        runs: a.runs,
        seed: a.seed,
        controllers: a.controllers.clone(),
        tuning: a.tuning.clone(),
        stop_time: a.stop_time,
        mismatch: a.mismatch,
        wind: a.wind.clone(),
    };
    let def = sweep::Definition::load(&path)
        .and_then(|d| d.with_overrides(&overrides))
        .map_err(|e| e.to_string())?;
    if a.list_conditions {
        let mut stdout = std::io::stdout().lock();
        for i in 0..def.runs {
            let c = sweep::generator::conditions(&def, i);
            writeln!(stdout, "{}", sweep::table::conditions_json(&def, &c))
                .map_err(|e| e.to_string())?;
        }
        return Ok(ExitCode::SUCCESS);
    }
    let workers = match a.workers {
        Some(n) if n < 1 => return Err(format!("--workers: {n} is out of range (at least 1)")),
        Some(n) => usize::try_from(n).unwrap_or(usize::MAX),
        None => std::thread::available_parallelism().map_or(1, |n| n.get()),
    };
    let fmus = study_fmus(cli, a.fmu_dir.as_deref())?;

    // docs/sweeps.md §5: the first Ctrl-C stops dispatching (the runs in flight finish and are
    // written), a second one exits at once; the CSV holds every finished run either way.
    let stop = std::sync::Arc::new(AtomicBool::new(false));
    let flag = stop.clone();
    let quiet = cli.quiet;
    ctrlc::set_handler(move || {
        if flag.swap(true, Ordering::SeqCst) {
            std::process::exit(130);
        }
        if !quiet {
            eprintln!(
                "harness: interrupted: finishing the runs in flight (Ctrl-C again to quit at once)"
            );
        }
    })
    .map_err(|e| format!("cannot install the Ctrl-C handler: {e}"))?;

    // docs/sweeps.md §6: n/N and an ETA, as a bar on a terminal, else a line per 10 %.
    let tty = std::io::stderr().is_terminal();
    let pb = if cli.quiet || !tty {
        ProgressBar::hidden()
    } else {
        let b = ProgressBar::with_draw_target(None, ProgressDrawTarget::stderr());
        b.set_style(
            ProgressStyle::with_template(
                "sweep [{bar:40}] {pos}/{len} runs, {elapsed_precise}, eta {eta}",
            )
            .expect("a valid template")
            .progress_chars("=> "),
        );
        b
    };
    let started = std::time::Instant::now();
    let mut last_tenth = None;
    let mut progress = |t: sweep::Tally| {
        if t.done == t.kept {
            pb.set_length(t.total as u64);
            pb.set_position(t.done as u64);
            pb.reset_eta();
        } else {
            pb.set_position(t.done as u64);
        }
        let tenth = (10 * t.done) / t.total.max(1);
        if cli.quiet || tty || last_tenth == Some(tenth) {
            return;
        }
        last_tenth = Some(tenth);
        let elapsed = started.elapsed().as_secs_f64();
        let ran = t.done - t.kept;
        let eta = if ran == 0 {
            "?".to_string()
        } else {
            format!("{:.0} s", elapsed / ran as f64 * (t.total - t.done) as f64)
        };
        eprintln!(
            "harness: sweep {}/{} runs, {elapsed:.0} s, eta {eta}",
            t.done, t.total
        );
    };
    let opts = sweep::ExecOptions {
        out: &a.out,
        resume: a.resume,
        workers,
        stop: &stop,
    };
    if a.resume {
        note(cli, &format!("resuming {}", a.out.display()));
    }
    let report = sweep::execute(&fmus, &def, &opts, &mut progress);
    pb.finish_and_clear();
    let report = report.map_err(|e| e.to_string())?;
    print!(
        "{}",
        sweep::table::summary(&report.rows, &report.header, &def)
    );
    note(
        cli,
        &format!(
            "{} of {} runs in {} ({} kept, {} run now in {:.1} s on {workers} workers)",
            report.rows.len(),
            report.total,
            a.out.display(),
            report.kept,
            report.ran,
            started.elapsed().as_secs_f64()
        ),
    );
    if report.interrupted {
        eprintln!(
            "harness: interrupted: {} of {} runs are in {}; run again with --resume to complete it",
            report.rows.len(),
            report.total,
            a.out.display()
        );
        return Ok(ExitCode::from(130));
    }
    Ok(ExitCode::SUCCESS)
}

fn bench_cmd(cli: &Cli, a: &BenchArgs) -> Result<ExitCode, String> {
    let fmus = study_fmus(cli, a.fmu_dir.as_deref())?;
    let root = package::workspace_root();
    let python = root.join(".venv/bin/python");
    let cosim = root.join("scripts/cosim.py");
    let fmpy_loop = root.join("scripts/bench_fmpy_loop.py");
    let opts = bench::BenchOptions {
        fmus,
        controllers: a.controllers.iter().map(|c| c.trim().to_string()).collect(),
        stop: a.stop_time,
        repeat: a.repeat,
        python: python.is_file().then_some(python),
        fmpy_loop: fmpy_loop.is_file().then_some(fmpy_loop),
        cosim: cosim.is_file().then_some(cosim),
    };
    let sp = spinner(cli, "bench");
    if !a.process_only {
        let results = bench::run(&opts, &|what| sp.set_message(what.to_string()));
        sp.set_message("bench");
        print!("{}", bench::report(&results?, &opts));
    }
    let exe = std::env::current_exe().map_err(|e| format!("this program's path: {e}"))?;
    let process = bench::run_process(&opts, &exe, &|what| sp.set_message(what.to_string()));
    sp.finish_and_clear();
    print!("{}", bench::report_process(&process?));
    Ok(ExitCode::SUCCESS)
}
