//! `cotransport batch SCENARIO… [--seeds N] [--organizer NAME[,NAME…]|all] [--out DIR]
//! [--jobs J] [--resume]`: every scenario × seed (× organizer) as its own simulated run, in
//! parallel, each written to `DIR/<scenario>-<organizer>-seed<k>/` exactly as `run` writes it,
//! then `DIR/summary.json` and `DIR/summary.html` and a table on stdout.
//!
//! With `--resume` a run whose folder already holds a finished run of the same scenario, seed and
//! organizer (its log.json read back and checked, its outcome not `interrupted`) is taken from
//! there instead of being run again, so an interrupted sweep goes on where it stopped. The
//! outputs of one run are written all at once (report::write_run_outputs), so a folder holds a
//! whole run or none.
//!
//! Each run is single-threaded and deterministic for its seed, so running them on separate
//! threads changes nothing but the wall time; the results are put back into job order before
//! anything is summarised.

use super::run::SAMPLE_PERIOD;
use crate::batch_summary::{BatchRun, RunError, Summary, write_batch_summary};
use crate::report::write_run_outputs;
use crate::sim_run::{RunOptions, simulate_until};
use anyhow::{Context, Result, anyhow, bail};
use indicatif::{ProgressBar, ProgressStyle};
use organization::Registration;
use scenario::Scenario;
use std::panic::AssertUnwindSafe;
use std::path::{Path, PathBuf};
use std::sync::Mutex;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};

/// Which organizers a batch runs, in registry order (the default one first), each once.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct OrganizerChoice(Vec<&'static Registration>);

impl OrganizerChoice {
    /// Every registered organizer.
    pub fn all() -> Self {
        Self(organization::ORGANIZERS.iter().collect())
    }

    /// These organizers (sorted into registry order, repeats dropped).
    pub fn of(organizers: impl IntoIterator<Item = &'static Registration>) -> Self {
        let mut v: Vec<_> = organizers.into_iter().collect();
        v.sort_by_key(|r| r.index());
        v.dedup();
        Self(v)
    }

    /// The organizers to run.
    pub fn organizers(&self) -> &[&'static Registration] {
        &self.0
    }
}

/// Parses `--organizer`: `all` (or `both`, its older name) for every registered organizer, else
/// a comma-separated list of registered names.
pub fn parse_organizers(arg: &str) -> Result<OrganizerChoice, String> {
    if arg == "all" || arg == "both" {
        return Ok(OrganizerChoice::all());
    }
    let picked = arg
        .split(',')
        .map(|name| organization::registry::find(name.trim()).map_err(|e| e.to_string()))
        .collect::<Result<Vec<_>, _>>()?;
    Ok(OrganizerChoice::of(picked))
}

/// What a batch is asked to do.
#[derive(Debug, Clone)]
pub struct BatchOptions {
    /// Scenario files or built-in names.
    pub scenarios: Vec<String>,
    /// Seeds 1..=seeds are run.
    pub seeds: u64,
    /// Organizers.
    pub organizers: OrganizerChoice,
    /// Output folder.
    pub out: PathBuf,
    /// Number of runs at a time; 0 means one per available core.
    pub jobs: usize,
    /// No progress bar and no per-run lines (the summary table is still returned).
    pub quiet: bool,
    /// Take the runs already finished in `out` from their folders instead of running them.
    pub resume: bool,
}

/// One run of the batch, before it is run.
#[derive(Debug, Clone)]
struct Job {
    scenario: usize,
    seed: u64,
    organizer: &'static Registration,
    dir: PathBuf,
}

/// Folder of one run inside the batch folder.
pub fn run_dir(out: &Path, scenario: &str, organizer: &Registration, seed: u64) -> PathBuf {
    out.join(crate::batch_summary::run_folder_name(
        scenario,
        organizer.name(),
        seed,
    ))
}

/// Runs the batch, writes every run folder and the summary; returns the summary. A run whose
/// simulation or output fails, or that panics, does not stop the others: it is listed with its
/// error in the summary, and the whole call fails after the summary has been written (a
/// transport that merely does not succeed is a result, not an error).
pub fn batch(opts: &BatchOptions) -> Result<Summary> {
    if opts.scenarios.is_empty() {
        bail!("batch needs at least one scenario");
    }
    if opts.seeds == 0 {
        bail!("--seeds must be at least 1");
    }
    let scenarios: Vec<Scenario> = opts
        .scenarios
        .iter()
        .map(|a| super::load_scenario(a).with_context(|| format!("scenario {a}")))
        .collect::<Result<_>>()?;
    for (i, s) in scenarios.iter().enumerate() {
        if let Some(j) = scenarios[..i].iter().position(|o| o.name == s.name) {
            bail!(
                "scenarios {} and {} are both named {:?}; their run folders would collide",
                opts.scenarios[j],
                opts.scenarios[i],
                s.name
            );
        }
    }

    let mut jobs = Vec::new();
    for (si, s) in scenarios.iter().enumerate() {
        for &organizer in opts.organizers.organizers() {
            for seed in 1..=opts.seeds {
                jobs.push(Job {
                    scenario: si,
                    seed,
                    organizer,
                    dir: run_dir(&opts.out, &s.name, organizer, seed),
                });
            }
        }
    }
    let threads = if opts.jobs == 0 {
        std::thread::available_parallelism().map_or(1, |n| n.get())
    } else {
        opts.jobs
    }
    .min(jobs.len());

    let bar = if opts.quiet {
        ProgressBar::hidden()
    } else {
        let b = ProgressBar::new(jobs.len() as u64);
        b.set_style(
            ProgressStyle::with_template("batch [{bar:40}] {pos}/{len} runs, {elapsed} elapsed")
                .expect("the template is a literal")
                .progress_chars("=> "),
        );
        b
    };
    let interrupt = crate::interrupt::stop_flag();
    let resumed = AtomicUsize::new(0);
    let results = run_all(&jobs, threads, interrupt, |job| {
        let s = &scenarios[job.scenario];
        let r = match opts.resume.then(|| finished_run(s, job)).flatten() {
            Some(done) => {
                resumed.fetch_add(1, Ordering::Relaxed);
                done
            }
            None => run_one(s, job),
        };
        match (&r, opts.quiet) {
            // `suspend`, not `bar.println`: that drops the line when stdout is not a terminal
            // and the bar is not drawn.
            (Ok((run, reason)), false) => bar.suspend(|| println!("{}", line(s, job, run, reason))),
            (Err(e), false) => bar.suspend(|| {
                println!(
                    "{} {} seed {}: ERROR {e:#}",
                    s.name,
                    job.organizer.name(),
                    job.seed
                )
            }),
            (_, true) => {}
        }
        bar.inc(1);
        r.map(|(run, _)| run)
    });
    bar.finish_and_clear();

    let mut runs = Vec::with_capacity(jobs.len());
    let mut errors = Vec::new();
    for (job, r) in jobs.iter().zip(results) {
        match r {
            Ok(run) => runs.push(run),
            Err(e) => errors.push(RunError {
                scenario: scenarios[job.scenario].name.clone(),
                seed: job.seed,
                organizer: job.organizer.name().to_string(),
                error: format!("{e:#}"),
            }),
        }
    }
    let summary = write_batch_summary(&opts.out, &runs, &errors)
        .with_context(|| format!("writing the batch summary into {}", opts.out.display()))?;
    if !opts.quiet {
        print!("{}", summary_table(&summary));
        if let Some(t) = crate::loss_table::loss_table(&summary.runs) {
            print!("{t}");
        }
        println!(
            "wrote {}/{{summary.json, summary.html}} and {} run folders",
            opts.out.display(),
            runs.len()
        );
        let resumed = resumed.load(Ordering::Relaxed);
        if opts.resume {
            println!(
                "resumed: {resumed} of {} runs taken from their folders, {} run now",
                jobs.len(),
                jobs.len() - resumed
            );
        }
    }
    if interrupt.load(Ordering::SeqCst) {
        return Err(super::Interrupted {
            what: format!(
                "{} of {} runs were started (those under way ended at their step, reason `interrupted`); the summary of them is in {}",
                runs.len(),
                jobs.len(),
                opts.out.display()
            ),
        }
        .into());
    }
    if !errors.is_empty() {
        let lines: Vec<String> = errors
            .iter()
            .map(|e| {
                format!(
                    "{} {} seed {}: {}",
                    e.scenario, e.organizer, e.seed, e.error
                )
            })
            .collect();
        bail!(
            "{} of {} runs could not be completed (listed in summary.json):\n  {}",
            errors.len(),
            jobs.len(),
            lines.join("\n  ")
        );
    }
    Ok(summary)
}

/// The error of a job that was not started because the batch was interrupted.
pub const NOT_RUN_INTERRUPTED: &str = "not run: the batch was interrupted";

/// Runs `work` on every job, `threads` at a time, and returns the results in job order. A job
/// that panics is that job's error (the panic's message), never the batch's end: the other
/// jobs run on, and the summary is written. Once `stop` is set no job is started (those under
/// way see it themselves); the rest are [`NOT_RUN_INTERRUPTED`].
fn run_all<J: Sync, T: Send>(
    jobs: &[J],
    threads: usize,
    stop: &AtomicBool,
    work: impl Fn(&J) -> Result<T> + Sync,
) -> Vec<Result<T>> {
    let results: Vec<Mutex<Option<Result<T>>>> = jobs.iter().map(|_| Mutex::new(None)).collect();
    let next = AtomicUsize::new(0);
    std::thread::scope(|scope| {
        for _ in 0..threads.max(1) {
            scope.spawn(|| {
                loop {
                    if stop.load(Ordering::SeqCst) {
                        break;
                    }
                    let k = next.fetch_add(1, Ordering::Relaxed);
                    let Some(job) = jobs.get(k) else { break };
                    let r = std::panic::catch_unwind(AssertUnwindSafe(|| work(job)))
                        .unwrap_or_else(|payload| {
                            Err(anyhow!("panicked: {}", panic_text(&*payload)))
                        });
                    // The lock is held only for this store, and no code that can panic runs
                    // under it; a poisoned slot would still hold a valid value.
                    *results[k].lock().unwrap_or_else(|e| e.into_inner()) = Some(r);
                }
            });
        }
    });
    results
        .into_iter()
        .map(|slot| {
            slot.into_inner()
                .unwrap_or_else(|e| e.into_inner())
                .unwrap_or_else(|| {
                    Err(if stop.load(Ordering::SeqCst) {
                        anyhow!(NOT_RUN_INTERRUPTED)
                    } else {
                        anyhow!("not run (a worker thread stopped)")
                    })
                })
        })
        .collect()
}

/// The message of a panic payload (`panic!` with a literal or a formatted string).
fn panic_text(payload: &(dyn std::any::Any + Send)) -> String {
    payload
        .downcast_ref::<&str>()
        .map(|s| s.to_string())
        .or_else(|| payload.downcast_ref::<String>().cloned())
        .unwrap_or_else(|| "(a panic without a message)".into())
}

/// One run: the same simulation and outputs as `cotransport run`. Returns the run and why it
/// stopped.
fn run_one(s: &Scenario, job: &Job) -> Result<(BatchRun, String)> {
    let opts = RunOptions {
        seed: job.seed,
        organizer: job.organizer,
        sample_period: SAMPLE_PERIOD,
    };
    let log = simulate_until(s, &opts, &mut |_, _| {}, crate::interrupt::stop_flag())?;
    let metrics = write_run_outputs(&job.dir, &log)?;
    batch_run(s, job, &log, metrics)
}

/// The run already finished in `job`'s folder, if it is one of this job: its log.json reads
/// back (format version and contents checked, report::read_run_log), its header is the one this
/// scenario, seed and organizer give (name, object, path, lab, robots), and it did not end
/// `interrupted`.
/// Anything else (no folder, another scenario's run, a damaged log) is `None`: run it again.
fn finished_run(s: &Scenario, job: &Job) -> Option<Result<(BatchRun, String)>> {
    let log = crate::report::read_run_log(&job.dir.join(crate::report::LOG_FILE)).ok()?;
    let expected = runlog::RunHeader::for_run(
        s,
        &s.object().ok()?.shape,
        &s.path_poses().ok()?,
        job.seed,
        job.organizer.name(),
        SAMPLE_PERIOD,
    );
    let header = runlog::RunHeader {
        provenance: None,
        ..log.header.clone()
    };
    if header != expected || log.outcome.end == runlog::RunEnd::Interrupted {
        return None;
    }
    let metrics = runlog::metrics::Metrics::from_log(&log).ok()?;
    Some(batch_run(s, job, &log, metrics))
}

/// The summary's row of a finished run and why it stopped.
fn batch_run(
    s: &Scenario,
    job: &Job,
    log: &runlog::RunLog,
    metrics: runlog::metrics::Metrics,
) -> Result<(BatchRun, String)> {
    let run = BatchRun {
        scenario: s.name.clone(),
        seed: job.seed,
        organizer: job.organizer.name().to_string(),
        metrics,
        object_path: log
            .samples
            .iter()
            .map(|x| [x.object[0], x.object[1]])
            .collect(),
        desired_path: log.header.path.iter().map(|p| [p[0], p[1]]).collect(),
        reason: log.outcome.reason.clone(),
        end: log.outcome.end,
        loses_robot: !s.fault_plan()?.robot_losses.is_empty(),
        robot_lost_at_s: crate::loss_table::first_loss(&log.events),
    };
    Ok((run, log.outcome.reason.clone()))
}

/// The line printed when a run finishes.
fn line(s: &Scenario, job: &Job, b: &BatchRun, reason: &str) -> String {
    format!(
        "{} {} seed {}: {} ({reason}); path error max {:.2} cm, median {:.2} cm",
        s.name,
        job.organizer.name(),
        job.seed,
        if b.metrics.success {
            "success"
        } else {
            "FAILURE"
        },
        100.0 * b.metrics.path_error_max_m,
        100.0 * b.metrics.path_error_median_m
    )
}

/// The summary as a fixed-width table: one line per scenario and organizer — success, path
/// error max (median over runs / worst run) and the mean of the runs' medians, median completion
/// time, median contact losses per run, median time until the whole team first pushes, and the
/// share of the time after it with a robot out of Push (median / worst run).
pub fn summary_table(s: &Summary) -> String {
    let opt = |v: Option<f64>, scale: f64| {
        v.map_or_else(|| "-".to_string(), |x| format!("{:.0}", scale * x))
    };
    let mut t = format!(
        "{:<18} {:<10} {:>7} {:>15} {:>10} {:>8} {:>7} {:>8} {:>13}\n",
        "scenario",
        "organizer",
        "success",
        "max med/worst",
        "median cm",
        "done s",
        "losses",
        "set-up s",
        "outside Push %"
    );
    for a in &s.aggregates {
        t.push_str(&format!(
            "{:<18} {:<10} {:>7} {:>15} {:>10} {:>8} {:>7} {:>8} {:>13}\n",
            a.scenario,
            a.organizer,
            format!("{}/{}", a.successes, a.runs),
            format!(
                "{:.2}/{:.2}",
                100.0 * a.path_error_max_median_m,
                100.0 * a.path_error_max_max_m
            ),
            format!("{:.2}", 100.0 * a.path_error_median_mean_m),
            opt(a.completion_time_median_s, 1.0),
            format!("{:.0}", a.contact_losses_median),
            opt(a.all_push_start_median_s, 1.0),
            format!(
                "{}/{}",
                opt(a.outside_push_share_median, 100.0),
                opt(a.outside_push_share_max, 100.0)
            ),
        ));
    }
    t
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_panicking_job_is_its_own_error_and_the_others_run() {
        for threads in [1, 3] {
            let jobs: Vec<u32> = (0..6).collect();
            let r = run_all(&jobs, threads, &AtomicBool::new(false), |&j| {
                if j == 2 {
                    panic!("job {j} blew up");
                }
                if j == 4 {
                    bail!("job {j} failed");
                }
                Ok(j * 10)
            });
            assert_eq!(r.len(), 6);
            for (j, x) in r.iter().enumerate() {
                match (j, x) {
                    (2, Err(e)) => assert_eq!(e.to_string(), "panicked: job 2 blew up"),
                    (4, Err(e)) => assert_eq!(e.to_string(), "job 4 failed"),
                    (_, Ok(v)) => assert_eq!(*v, j as u32 * 10),
                    _ => panic!("job {j}: {x:?}"),
                }
            }
        }
    }

    fn names(c: &OrganizerChoice) -> Vec<&'static str> {
        c.organizers().iter().map(|r| r.name()).collect()
    }

    #[test]
    fn organizer_lists_all_and_unknown_names() {
        let every: Vec<_> = organization::registry::names().collect();
        assert_eq!(names(&parse_organizers("all").unwrap()), every);
        assert_eq!(names(&parse_organizers("both").unwrap()), every);
        // Registry order and no repeats, whatever the order asked for.
        let c = parse_organizers("geometric, force,geometric").unwrap();
        assert_eq!(names(&c), ["force", "geometric"]);
        assert_eq!(
            names(&parse_organizers("geometric").unwrap()),
            ["geometric"]
        );
        let e = parse_organizers("force,forse").unwrap_err();
        assert!(e.contains("forse") && e.contains("force, geometric"), "{e}");
    }
}
