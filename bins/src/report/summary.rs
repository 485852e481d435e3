//! The metrics of a finished run as a short table on stdout: what `run`, `batch` and `launch`
//! print. It sits with the run's other outputs, not in `cli::run`, because `launch`'s processes
//! (`crate::lcm_run`) print it too and `cli` is what starts them.

use runlog::metrics::Metrics;

/// Prints the metrics as a short table.
pub fn print_metrics(name: &str, m: &Metrics, reason: &str, wall: f64, simulated: f64) {
    println!(
        "{name}: {} ({reason}); path error max {:.1} cm, median {:.1} cm; completion {}; {} reorganizations, {} safety events",
        if m.success { "success" } else { "FAILURE" },
        m.path_error_max_m * 100.0,
        m.path_error_median_m * 100.0,
        m.completion_time_s
            .map_or("-".to_string(), |t| format!("{t:.1} s")),
        m.reorganizations,
        m.safety_events,
    );
    for r in &m.robots {
        println!(
            "  robot {}: force RMS {:.2} N, orientation error p95 {:.2}° max {:.2}°, max desired force {:.2} N, push time {:.1} s",
            r.id,
            r.force_rms_n,
            r.orientation_error_p95_deg,
            r.orientation_error_max_deg,
            r.max_desired_force_n,
            r.push_time_s
        );
    }
    println!(
        "  simulated {simulated:.0} s in {wall:.1} s wall time ({:.0}× real time)",
        simulated / wall.max(1e-9)
    );
}
