//! `cloth_replay`'s command line: its three commands' options, parsed into plain structs.
//! A bad command line is a [`UsageError`] naming the option.

use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use super::replay::Progress;

use super::live::{PlayOptions, RecordOptions};
use crate::bag::Compression;
use crate::skeleton::bvh::{BvhOptions, Units, UpAxis};

/// A bad command line, and why.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("{0}")]
pub struct UsageError(pub String);

fn usage(msg: impl Into<String>) -> UsageError {
    UsageError(msg.into())
}

/// Splits `--flag value` / `--flag=value` options from positionals.
struct Opts {
    args: Vec<String>,
    i: usize,
}

impl Opts {
    fn new(args: &[String]) -> Self {
        Opts {
            args: args.to_vec(),
            i: 0,
        }
    }

    /// Next item: `(flag, inline value)` for an option, or a positional.
    fn next(&mut self) -> Option<(String, Option<String>)> {
        let a = self.args.get(self.i)?.clone();
        self.i += 1;
        if a.starts_with("--") {
            if let Some((f, v)) = a.split_once('=') {
                return Some((f.to_string(), Some(v.to_string())));
            }
        }
        Some((a, None))
    }

    fn value(&mut self, flag: &str, inline: Option<String>) -> Result<String, UsageError> {
        if let Some(v) = inline {
            return Ok(v);
        }
        let v = self
            .args
            .get(self.i)
            .cloned()
            .ok_or_else(|| usage(format!("{flag} needs a value")))?;
        self.i += 1;
        Ok(v)
    }

    fn number(&mut self, flag: &str, inline: Option<String>, min: f64) -> Result<f64, UsageError> {
        let v = self.value(flag, inline)?;
        match v.parse::<f64>() {
            Ok(x) if x.is_finite() && x >= min => Ok(x),
            _ => Err(usage(format!(
                "{flag} {v}: expected a number of at least {min}"
            ))),
        }
    }
}

fn parse_compression(c: &str) -> Result<Compression, UsageError> {
    match c {
        "none" => Ok(Compression::None),
        "zstd" => Ok(Compression::Zstd),
        "lz4" => Ok(Compression::Lz4),
        c => Err(usage(format!(
            "--compression {c}: expected none, zstd or lz4"
        ))),
    }
}

fn is_flag(s: &str) -> bool {
    s.starts_with('-') && s.len() > 1
}

/// The replay command's options.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ReplayArgs {
    /// The input bag or BVH file.
    pub input: PathBuf,
    /// The output bag.
    pub output: PathBuf,
    /// `--summary-json`.
    pub summary: Option<PathBuf>,
    /// `--settle`, s.
    pub settle: f64,
    /// `--progress` / `--no-progress` (default: on a terminal).
    pub progress: Option<bool>,
    /// `--compression`.
    pub compression: Compression,
    /// `--bvh-units` (default: `skeleton.bvh_units`).
    pub units: Option<Units>,
    /// `--bvh-up` (default: `skeleton.bvh_up`).
    pub up: Option<UpAxis>,
    /// `--bvh-scale` and `--bvh-mirror` (units and up axis from the fields above).
    pub bvh: BvhOptions,
    /// `--layer-pass` (hidden): the experimental layer pass, for studies.
    pub layer_pass: bool,
}

/// Parses `INPUT --out OUTPUT [OPTIONS]`.
pub fn replay_args(args: &[String]) -> Result<ReplayArgs, UsageError> {
    let mut o = Opts::new(args);
    let (mut input, mut output) = (None, None);
    let mut r = ReplayArgs::default();
    while let Some((a, inline)) = o.next() {
        match a.as_str() {
            "-o" | "--out" => output = Some(o.value(&a, inline)?.into()),
            "--bvh-units" => {
                let v = o.value(&a, inline)?;
                r.units = Some(Units::from_name(&v).ok_or_else(|| {
                    usage(format!("--bvh-units {v:?}: one of auto, m, cm, inch, cmu"))
                })?);
            }
            "--bvh-up" => {
                let v = o.value(&a, inline)?;
                r.up = Some(
                    UpAxis::from_name(&v)
                        .ok_or_else(|| usage(format!("--bvh-up {v:?}: one of y, z")))?,
                );
            }
            "--bvh-scale" => {
                r.bvh.scale = o.number(&a, inline, 0.01)?;
                if r.bvh.scale > 100.0 {
                    return Err(usage("--bvh-scale: at most 100"));
                }
            }
            "--bvh-mirror" => r.bvh.mirror = true,
            "--layer-pass" => r.layer_pass = true,
            "--summary-json" => r.summary = Some(o.value(&a, inline)?.into()),
            "--settle" => r.settle = o.number(&a, inline, 0.0)?,
            "--progress" => r.progress = Some(true),
            "--no-progress" => r.progress = Some(false),
            "--compression" => r.compression = parse_compression(&o.value(&a, inline)?)?,
            f if is_flag(f) => return Err(usage(format!("unknown option {f}"))),
            _ if input.is_none() => input = Some(a.into()),
            _ => return Err(usage(format!("unexpected argument '{a}' (one INPUT only)"))),
        }
    }
    r.input = input.ok_or_else(|| usage("missing INPUT"))?;
    r.output = output.ok_or_else(|| usage("missing --out OUTPUT"))?;
    if r.settle > 3600.0 {
        return Err(usage("--settle: at most 3600 s"));
    }
    Ok(r)
}

/// Parses `record`'s options.
pub fn record_args(args: &[String]) -> Result<RecordOptions, UsageError> {
    let mut o = Opts::new(args);
    let mut output: Option<PathBuf> = None;
    let mut r = RecordOptions {
        output: PathBuf::new(),
        duration: None,
        max_messages: None,
        topics: Vec::new(),
        compression: Compression::None,
        best_effort: false,
    };
    while let Some((a, inline)) = o.next() {
        match a.as_str() {
            "-o" | "--out" => output = Some(o.value(&a, inline)?.into()),
            "--compression" => r.compression = parse_compression(&o.value(&a, inline)?)?,
            "--best-effort" => r.best_effort = true,
            // The default now; still accepted.
            "--reliable" => r.best_effort = false,
            "--duration" => r.duration = Some(o.number(&a, inline, 0.0)?),
            "--max-messages" => r.max_messages = Some(o.number(&a, inline, 1.0)? as u64),
            f if is_flag(f) => return Err(usage(format!("record: unknown option {f}"))),
            _ => r.topics.push(a),
        }
    }
    r.output = output.ok_or_else(|| usage("record: missing --out BAG"))?;
    Ok(r)
}

/// Parses `play`'s options.
pub fn play_args(args: &[String]) -> Result<PlayOptions, UsageError> {
    let mut o = Opts::new(args);
    let mut bag: Option<PathBuf> = None;
    let mut p = PlayOptions {
        bag: PathBuf::new(),
        rate: 1.0,
        looping: false,
        delay: 0.5,
        duration: None,
        wait_for_subscriber: None,
    };
    while let Some((a, inline)) = o.next() {
        match a.as_str() {
            "--rate" | "-r" => p.rate = o.number(&a, inline, 1e-3)?,
            "--wait-for-subscriber" => p.wait_for_subscriber = Some(o.number(&a, inline, 0.0)?),
            "--loop" | "-l" => p.looping = true,
            "--delay" | "-d" => p.delay = o.number(&a, inline, 0.0)?,
            "--duration" => p.duration = Some(o.number(&a, inline, 0.0)?),
            f if is_flag(f) => return Err(usage(format!("play: unknown option {f}"))),
            _ if bag.is_none() => bag = Some(a.into()),
            _ => return Err(usage(format!("play: unexpected argument '{a}'"))),
        }
    }
    p.bag = bag.ok_or_else(|| usage("play: missing BAG"))?;
    Ok(p)
}

/// Set on SIGINT or SIGTERM. Registered before any output exists, so an interrupt always
/// reaches code that removes the temporary output.
pub fn stop_flag() -> std::io::Result<&'static AtomicBool> {
    use tokio::signal::unix::{signal, SignalKind};
    static STOP: AtomicBool = AtomicBool::new(false);
    let rt = tokio::runtime::Builder::new_current_thread()
        .enable_all()
        .build()?;
    let (mut int, mut term) = rt.block_on(async {
        Ok::<_, std::io::Error>((
            signal(SignalKind::interrupt())?,
            signal(SignalKind::terminate())?,
        ))
    })?;
    std::thread::spawn(move || {
        rt.block_on(async {
            tokio::select! {
                _ = int.recv() => {}
                _ = term.recv() => {}
            }
        });
        STOP.store(true, Ordering::SeqCst);
    });
    Ok(&STOP)
}

/// The progress line on stderr: on a terminal for runs over 2 s, or always with --progress.
pub struct ProgressPrinter {
    show: bool,
    forced: bool,
    tty: bool,
    last_line: Instant,
    /// A line was printed.
    pub printed: bool,
}

impl ProgressPrinter {
    /// `progress` as `--progress`/`--no-progress` said, on a terminal or not.
    pub fn new(progress: Option<bool>, tty: bool) -> Self {
        ProgressPrinter {
            show: progress.unwrap_or(tty),
            forced: progress == Some(true),
            tty,
            last_line: Instant::now(),
            printed: false,
        }
    }

    /// Prints `p` if a line is due.
    pub fn print(&mut self, p: &Progress) {
        let soon = !self.forced && p.wall_s < 2.0;
        if !self.show || soon || self.last_line.elapsed() < Duration::from_secs(1) {
            return;
        }
        self.last_line = Instant::now();
        let pct = if p.total_s > 0.0 {
            100.0 * p.done_s / p.total_s
        } else {
            100.0
        };
        let rt = if p.wall_s > 0.0 {
            p.done_s / p.wall_s
        } else {
            0.0
        };
        let line = format!(
            "cloth_replay: {:.1}/{:.1} s of input ({pct:.0}%), {} frames, {rt:.0}x real time",
            p.done_s, p.total_s, p.frames
        );
        if self.tty {
            eprint!("\r{line}   ");
        } else {
            eprintln!("{line}");
        }
        self.printed = true;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn args(s: &str) -> Vec<String> {
        s.split_whitespace().map(String::from).collect()
    }

    #[test]
    fn replay_options_parse_both_spellings_and_refuse_bad_values() {
        let r = replay_args(&args(
            "in.mcap --out=out.mcap --settle 2 --compression zstd",
        ))
        .unwrap();
        assert_eq!((r.input, r.output), ("in.mcap".into(), "out.mcap".into()));
        assert_eq!((r.settle, r.compression), (2.0, Compression::Zstd));
        let e = replay_args(&args("in.mcap -o x --settle -1")).unwrap_err();
        assert_eq!(e.0, "--settle -1: expected a number of at least 0");
        assert_eq!(
            replay_args(&args("in.mcap")).unwrap_err().0,
            "missing --out OUTPUT"
        );
        assert_eq!(
            replay_args(&args("a b -o x")).unwrap_err().0,
            "unexpected argument 'b' (one INPUT only)"
        );
        assert!(replay_args(&args("a -o x --bvh-scale 101")).is_err());
    }

    #[test]
    fn record_and_play_options_have_their_defaults() {
        let r = record_args(&args("--out b.mcap /tf")).unwrap();
        assert_eq!(r.topics, vec!["/tf".to_string()]);
        assert!(!r.best_effort && r.duration.is_none());
        assert_eq!(record_args(&[]).unwrap_err().0, "record: missing --out BAG");
        let p = play_args(&args("b.mcap --loop --rate 2")).unwrap();
        assert_eq!((p.rate, p.looping, p.delay), (2.0, true, 0.5));
        assert_eq!(
            play_args(&args("--bogus")).unwrap_err().0,
            "play: unknown option --bogus"
        );
    }
}
