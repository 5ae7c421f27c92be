//! Process plumbing shared by the tests that start the real binary: every launcher in its own
//! process group under a watchdog, killed and reaped whatever happens, and unique output folders.
#![allow(dead_code)]

use hawk_bus::ipc;
use hawk_bus::run::RunId;
use hawk_output::summary::WALL_CLOCK_FIELDS;
use nix::sys::signal::{killpg, Signal};
use nix::unistd::Pid;
use std::os::unix::process::CommandExt;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output, Stdio};
use std::time::{Duration, Instant};

pub const WATCHDOG: Duration = Duration::from_secs(180);

/// A run long enough to be hit mid-flight (~15 000 ticks, a few seconds multi-process): the
/// paper-4.1 swarm starting 50–60 km out. Its outcome does not matter to these tests. Its
/// threats are centre-line ones: that far out the UAVs do not arrive within the duration, so
/// there is no nominal arrival to place threats before (and no pilot flight to wait for).
pub const LONG: [&str; 6] = [
    "--set",
    "init.uav_region.distance=[50000.0, 60000.0]",
    "--set",
    "params.D_com=60000",
    "--set",
    "init.threat_region.placement=centre-line",
];

pub fn repo() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// A fresh path under the temp dir, unique to this test process and `name`: removed when the
/// test that made it passes, kept when it fails (to be looked at).
pub fn out_dir(name: &str) -> OutDir {
    let d = std::env::temp_dir().join(format!("hawk-test-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    OutDir(d)
}

/// A test's output folder (see [`out_dir`]); derefs to its path.
#[derive(Debug)]
pub struct OutDir(PathBuf);

impl std::ops::Deref for OutDir {
    type Target = PathBuf;
    fn deref(&self) -> &PathBuf {
        &self.0
    }
}

impl AsRef<std::path::Path> for OutDir {
    fn as_ref(&self) -> &std::path::Path {
        &self.0
    }
}

impl AsRef<std::ffi::OsStr> for OutDir {
    fn as_ref(&self) -> &std::ffi::OsStr {
        self.0.as_os_str()
    }
}

impl Drop for OutDir {
    fn drop(&mut self) {
        // A run folder can be hundreds of MB: a passing suite must not leave them behind.
        if !std::thread::panicking() {
            let _ = std::fs::remove_dir_all(&self.0);
        }
    }
}

pub fn hawk(args: &[&str]) -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_hawk"));
    c.current_dir(repo())
        .args(args)
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .process_group(0);
    c
}

/// Whether this process ignores SIGINT, as a background job of a non-interactive shell does
/// (`cmd &`): its children inherit that, and a SIGINT sent to them is then lost.
pub fn sigint_ignored() -> bool {
    std::fs::read_to_string("/proc/self/status")
        .ok()
        .and_then(|s| {
            s.lines()
                .find_map(|l| l.strip_prefix("SigIgn:"))
                .and_then(|m| u64::from_str_radix(m.trim(), 16).ok())
        })
        .is_some_and(|mask| mask & (1 << (Signal::SIGINT as i32 - 1)) != 0)
}

/// [`hawk`] with SIGINT at its default action, whatever this process inherited: through
/// python3, which resets it and execs hawk in the same process (a disposition can only be
/// reset by the process itself, and this crate has no unsafe code to do it between fork and
/// exec).
pub fn hawk_default_sigint(args: &[&str]) -> Command {
    if !sigint_ignored() {
        return hawk(args);
    }
    let mut c = Command::new("python3");
    c.current_dir(repo())
        .args([
            "-c",
            "import os, signal, sys; signal.signal(signal.SIGINT, signal.SIG_DFL); \
             os.execv(sys.argv[1], sys.argv[1:])",
            env!("CARGO_BIN_EXE_hawk"),
        ])
        .args(args)
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .process_group(0);
    c
}

/// A launcher and its process group, killed (SIGKILL to the group) and reaped on drop.
pub struct Group(pub Child);

impl Group {
    pub fn start(args: &[&str]) -> Group {
        Group(hawk(args).spawn().expect("start hawk"))
    }

    pub fn pid(&self) -> Pid {
        Pid::from_raw(self.0.id() as i32)
    }

    /// The launcher's exit, under the watchdog; on timeout the whole group is killed.
    pub fn finish(mut self) -> Output {
        let start = Instant::now();
        while self.0.try_wait().expect("try_wait").is_none() {
            if start.elapsed() > WATCHDOG {
                let _ = killpg(self.pid(), Signal::SIGKILL);
                panic!("watchdog: hawk did not finish in {WATCHDOG:?}");
            }
            std::thread::sleep(Duration::from_millis(10));
        }
        let child = std::mem::replace(&mut self.0, Command::new("true").spawn().unwrap());
        child.wait_with_output().expect("output")
    }
}

impl Drop for Group {
    fn drop(&mut self) {
        let _ = killpg(self.pid(), Signal::SIGKILL);
        let _ = self.0.wait();
    }
}

pub fn run(args: &[&str]) -> Output {
    Group::start(args).finish()
}

/// `hawk run CONFIG MODE… EXTRA… --out OUT`; panics unless the run finished (exit 0 or 1),
/// and returns which.
pub fn run_mode(config: &str, mode: &[&str], extra: &[&str], out: &Path) -> Option<i32> {
    let mut a = vec!["run", config, "--no-plots", "--quiet", "--force"];
    a.extend_from_slice(mode);
    a.extend_from_slice(extra);
    a.extend(["--out", out.to_str().unwrap()]);
    let o = run(&a);
    assert!(matches!(o.status.code(), Some(0 | 1)), "{a:?}: {o:?}");
    o.status.code()
}

pub fn summary(out: &Path) -> serde_json::Value {
    let text = std::fs::read_to_string(out.join("summary.json")).expect("summary.json");
    serde_json::from_str(&text).expect("summary json")
}

/// `summary.json` without what depends on the wall clock or on how the run was carried: what
/// every run of one scenario and seed shares, in-process, over iceoryx2, over zenoh.
pub fn replayable(out: &Path) -> serde_json::Value {
    let mut s = summary(out);
    let obj = s.as_object_mut().unwrap();
    for f in WALL_CLOCK_FIELDS.iter().chain(&["mode"]) {
        obj.remove(*f);
    }
    s
}

/// Where run folder `a` differs from `b`, if it does: the first line of `agents.csv` or
/// `world.csv` that differs (or is missing: an empty recording counts as differing), with
/// `a`'s events, deaths and bus account to say why; else its replayable summary.
pub fn first_difference(a: &Path, b: &Path) -> Option<String> {
    for f in ["agents.csv", "world.csv"] {
        let x = std::fs::read_to_string(a.join(f)).unwrap();
        let y = std::fs::read_to_string(b.join(f)).unwrap();
        if !x.is_empty() && x == y {
            continue;
        }
        let (mut xs, mut ys) = (x.lines(), y.lines());
        let mut line = 1;
        let (here, there) = loop {
            match (xs.next(), ys.next()) {
                (Some(p), Some(q)) if p == q => line += 1,
                (p, q) => break (p.unwrap_or("(end)"), q.unwrap_or("(end)")),
            }
        };
        let s = summary(a);
        return Some(format!(
            "{f} line {line}:\n  here      {here}\n  reference {there}\n\
             events {}\ndeaths {}\nbus {}",
            s["events"], s["processes"]["deaths"], s["bus"]
        ));
    }
    let (x, y) = (replayable(a), replayable(b));
    (x != y).then(|| format!("summary.json:\n  here      {x}\n  reference {y}"))
}

/// Run folders `a` and `b` hold the same run: the same recordings, byte for byte, and the same
/// replayable summary.
pub fn assert_same_run(a: &Path, b: &Path) {
    if let Some(d) = first_difference(a, b) {
        panic!("{} differs from {}: {d}", a.display(), b.display());
    }
}

/// Live (non-zombie) processes of process group `pgid`, with their command lines.
pub fn group_members(pgid: Pid) -> Vec<(i32, String)> {
    let mut out = Vec::new();
    for entry in std::fs::read_dir("/proc").unwrap().flatten() {
        let Ok(pid) = entry.file_name().to_string_lossy().parse::<i32>() else {
            continue;
        };
        let Ok(stat) = std::fs::read_to_string(format!("/proc/{pid}/stat")) else {
            continue;
        };
        let Some(rest) = stat.rsplit_once(')').map(|(_, r)| r) else {
            continue;
        };
        let fields: Vec<&str> = rest.split_whitespace().collect();
        if fields.len() < 3 || fields[0] == "Z" || fields[2] != pgid.as_raw().to_string() {
            continue;
        }
        let cmd = std::fs::read(format!("/proc/{pid}/cmdline"))
            .map(|b| String::from_utf8_lossy(&b).replace('\0', " "))
            .unwrap_or_default();
        out.push((pid, cmd));
    }
    out
}

/// The group's children playing `role` (`world` or `agent`): their subcommand is the role
/// (`hawk agent` over zenoh) or `run-<role>` (the launcher's hidden roles).
pub fn children(g: &Group, role: &str) -> Vec<(i32, String)> {
    let ipc = format!("run-{role}");
    group_members(g.pid())
        .into_iter()
        .filter(|(pid, cmd)| {
            *pid != g.pid().as_raw()
                && cmd
                    .split(' ')
                    .nth(1)
                    .is_some_and(|sub| sub == role || sub == ipc)
        })
        .collect()
}

/// Waits until the world and `n` agents run; the run id from their command lines.
pub fn wait_for_children(g: &Group, n: usize) -> RunId {
    let start = Instant::now();
    loop {
        let agents = children(g, "agent");
        let world = children(g, "world");
        if agents.len() >= n && !world.is_empty() {
            // The run file is named after the run: `hawk-<run id>.run.json`.
            let file = world[0]
                .1
                .split_whitespace()
                .skip_while(|a| *a != "--run")
                .nth(1)
                .expect("--run on the world's command line");
            let id = Path::new(file)
                .file_name()
                .and_then(|n| n.to_str()?.strip_prefix("hawk-")?.strip_suffix(".run.json"))
                .expect("a run file named after its run");
            return RunId::new(id).unwrap();
        }
        assert!(start.elapsed() < WATCHDOG, "children never started");
        std::thread::sleep(Duration::from_millis(5));
    }
}

/// Waits until the world and `agents` agents of `run` have all their ports, i.e. the run
/// plays or is about to: a process (or its node) existing says nothing about its ports, and
/// a test that kills or intrudes earlier tests startup instead.
pub fn wait_until_connected(run: &RunId, agents: usize) {
    let start = Instant::now();
    let want = hawk_bus::ipc::Connected {
        world: true,
        agents,
    };
    while hawk_bus::ipc::connected(run).unwrap_or_default() != want {
        assert!(start.elapsed() < WATCHDOG, "the run never connected");
        std::thread::sleep(Duration::from_millis(10));
    }
}

/// `hawk run <config> <extra> --no-plots --quiet --out <out>`, started, not waited for.
pub fn start_run(config: &str, extra: &[&str], out: &Path) -> Group {
    let mut a = vec!["run", config, "--no-plots", "--quiet"];
    a.extend_from_slice(extra);
    a.extend(["--out", out.to_str().unwrap()]);
    Group::start(&a)
}

/// Waits until the run of `g` plays: the world and `agents` agents connected, plus 100 ms of
/// ticks. Returns the run id.
pub fn wait_until_playing(g: &Group, agents: usize) -> RunId {
    let run = wait_for_children(g, agents);
    wait_until_connected(&run, agents);
    std::thread::sleep(Duration::from_millis(100));
    run
}

/// A fresh run after a crash: finishes, leaves nothing of itself, and the dead run's
/// leftovers are gone too.
pub fn next_run_is_clean(dead: &RunId, name: &str) {
    let next = out_dir(name);
    let o = run(&[
        "run",
        "configs/smoke.toml",
        "--no-plots",
        "--quiet",
        "--out",
        next.to_str().unwrap(),
    ]);
    assert!(matches!(o.status.code(), Some(0 | 1)), "{o:?}");
    let s = summary(&next);
    let id = RunId::new(s["processes"]["run_id"].as_str().unwrap()).unwrap();
    assert_eq!(ipc::leftover_files(&id).unwrap(), Vec::<PathBuf>::new());
    assert_eq!(ipc::leftover_files(dead).unwrap(), Vec::<PathBuf>::new());
    let _ = std::fs::remove_dir_all(next);
}

/// Waits (up to 10 s) until no process of group `pgid` is left.
pub fn wait_until_gone(pgid: Pid) {
    let start = Instant::now();
    while !group_members(pgid).is_empty() {
        assert!(
            start.elapsed() < Duration::from_secs(10),
            "processes left: {:?}",
            group_members(pgid)
        );
        std::thread::sleep(Duration::from_millis(10));
    }
}

/// Entries next to `out` that are temporary folders of it (`.<name>.partial-<pid>`).
pub fn partials_of(out: &Path) -> Vec<PathBuf> {
    let name = out.file_name().unwrap().to_string_lossy().into_owned();
    let prefix = format!(".{name}.partial-");
    std::fs::read_dir(out.parent().unwrap())
        .map(|d| {
            d.flatten()
                .filter(|e| e.file_name().to_string_lossy().starts_with(&prefix))
                .map(|e| e.path())
                .collect()
        })
        .unwrap_or_default()
}

/// splitmix64: the tests' own seeded stream (no dependency for a few random numbers).
pub struct Rng(pub u64);

impl Rng {
    pub fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// Uniform in `lo..hi`.
    pub fn below(&mut self, lo: u64, hi: u64) -> u64 {
        lo + self.next() % (hi - lo).max(1)
    }

    /// Uniform in `[lo, hi)`.
    pub fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * (self.next() >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// One run of a paper scenario at its demo seed ([`run_mode`] of `configs/<name>.toml`) in one
/// mode: its folder and the launcher's exit code.
#[derive(Debug)]
pub struct PaperRun {
    pub dir: OutDir,
    pub code: Option<i32>,
}

/// Tests that read a shared [`paper_run`]: the last of them to call [`paper_run_read`] removes
/// its folder.
const PAPER_RUN_READERS: usize = 2;

type PaperRunSlot = (
    std::sync::OnceLock<PaperRun>,
    std::sync::atomic::AtomicUsize,
);

fn paper_run_slot(name: &str, in_process: bool) -> &'static PaperRunSlot {
    static SLOTS: [PaperRunSlot; 4] = [const {
        (
            std::sync::OnceLock::new(),
            std::sync::atomic::AtomicUsize::new(0),
        )
    }; 4];
    let scenario = match name {
        "paper-4.1" => 0,
        "paper-4.2" => 1,
        other => panic!("no shared run of {other}"),
    };
    &SLOTS[2 * scenario + usize::from(in_process)]
}

/// The paper scenario `name` (`paper-4.1` or `paper-4.2`) played once per test binary in each
/// mode, for the golden digests (`golden.rs`) and the modes' byte identity (`multiprocess.rs`)
/// alike: the first test to ask plays it, the other waits for it and reads the same folder.
pub fn paper_run(name: &str, in_process: bool) -> &'static PaperRun {
    paper_run_slot(name, in_process).0.get_or_init(|| {
        let (mode, args): (_, &[&str]) = if in_process {
            ("ip", &["--in-process"])
        } else {
            ("mp", &[])
        };
        let dir = out_dir(&format!("paper-run-{name}-{mode}"));
        let code = run_mode(&format!("configs/{name}.toml"), args, &[], &dir);
        PaperRun { dir, code }
    })
}

/// A reader of [`paper_run`]`(name, in_process)` is done with it: the last one removes the
/// folder (a failed reader never gets here, and leaves it to look at).
pub fn paper_run_read(name: &str, in_process: bool) {
    let (run, readers) = paper_run_slot(name, in_process);
    let done = readers.fetch_add(1, std::sync::atomic::Ordering::SeqCst) + 1;
    if done == PAPER_RUN_READERS {
        if let Some(r) = run.get() {
            let _ = std::fs::remove_dir_all(&*r.dir);
        }
    }
}
