//! `cotransport report` on damaged and forged logs: a clear error with exit status 1, never a panic
//! (101); damage that leaves the run readable is printed as warnings with counts. Built from the
//! recording corpus `fuzz/corpus/lcmlog/run.lcmlog`.

use runlog::recording::{LogWriter, RUN_HEADER, read_events};
use std::path::{Path, PathBuf};
use std::process::Command;

fn corpus() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../fuzz/corpus/lcmlog/run.lcmlog")
}

/// The corpus recording with its run header changed by `header` and every event's data by
/// `data` (given the event's index).
fn write_variant(
    out: &Path,
    header: impl Fn(&mut serde_json::Value),
    data: impl Fn(usize, &mut Vec<u8>),
) {
    let mut w = LogWriter::new(Vec::new());
    for (i, mut e) in read_events(&corpus()).unwrap().into_iter().enumerate() {
        if e.channel.ends_with(RUN_HEADER) {
            let mut v: serde_json::Value = serde_json::from_slice(&e.data).unwrap();
            header(&mut v);
            e.data = serde_json::to_vec(&v).unwrap();
        } else {
            data(i, &mut e.data);
        }
        w.write(e.utime, &e.channel, &e.data).unwrap();
    }
    std::fs::write(out, w.finish().unwrap()).unwrap();
}

fn report(log: &Path, out: &Path) -> (i32, String, String) {
    let o = Command::new(env!("CARGO_BIN_EXE_cotransport"))
        .arg("report")
        .arg(log)
        .arg("--out")
        .arg(out)
        .env_remove(comms::auth::KEY_FILE_ENV)
        .output()
        .unwrap();
    (
        o.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&o.stdout).into_owned(),
        String::from_utf8_lossy(&o.stderr).into_owned(),
    )
}

#[test]
fn header_fields_out_of_range_are_errors_not_panics() {
    let tmp = tempfile::tempdir().unwrap();
    let cases: [(&str, serde_json::Value, &str); 4] = [
        (
            "robots",
            serde_json::json!(1_000_000_000_000_000_000u64),
            "`robots`",
        ),
        ("robots", serde_json::json!(0), "`robots`"),
        ("robots", serde_json::json!(3), "says 3 robots"),
        ("version", serde_json::json!(99), "version 99"),
    ];
    for (k, (field, value, expect)) in cases.into_iter().enumerate() {
        let log = tmp.path().join(format!("h{k}.lcmlog"));
        write_variant(&log, |h| h["header"][field] = value.clone(), |_, _| {});
        let (rc, _, err) = report(&log, &tmp.path().join(format!("o{k}")));
        assert_eq!(rc, 1, "{field} = {value}: {err}");
        assert!(err.contains(expect), "{field} = {value}: {err}");
        assert!(
            !tmp.path().join(format!("o{k}")).exists(),
            "nothing written"
        );
    }
}

#[test]
fn corrupt_events_and_trailing_garbage_are_warnings_with_counts() {
    let tmp = tempfile::tempdir().unwrap();
    let log = tmp.path().join("c.lcmlog");
    // Every third event's payload cut short.
    write_variant(
        &log,
        |_| {},
        |i, d| {
            if i % 3 == 0 {
                d.truncate(d.len() / 2);
            }
        },
    );
    let mut bytes = std::fs::read(&log).unwrap();
    bytes.extend_from_slice(b"garbage at the end of the file");
    std::fs::write(&log, &bytes).unwrap();
    let (rc, out, err) = report(&log, &tmp.path().join("o"));
    assert_eq!(rc, 0, "{err}");
    assert!(out.contains("wrote"), "{out}");
    assert!(
        err.contains("warning: ") && err.contains("events are corrupt"),
        "{err}"
    );
    assert!(err.contains("30 bytes in 1 stretch"), "{err}");
}

#[test]
fn a_log_json_with_samples_out_of_order_is_refused() {
    let tmp = tempfile::tempdir().unwrap();
    let (rc, _, err) = report(&corpus(), &tmp.path().join("ok"));
    assert_eq!(rc, 0, "{err}");
    let json = tmp.path().join("ok/log.json");
    let mut v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    v["samples"].as_array_mut().unwrap().swap(3, 4);
    let bad = tmp.path().join("bad.json");
    std::fs::write(&bad, serde_json::to_string(&v).unwrap()).unwrap();
    let (rc, _, err) = report(&bad, &tmp.path().join("o"));
    assert_eq!(rc, 1, "{err}");
    assert!(err.contains("sample 4"), "{err}");
}
