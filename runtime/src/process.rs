//! The shell's dealings with operating-system processes, wherever it has them: room for the shared-memory file descriptors of a run
//! ([`raise_open_files`]), and the one supervisor of the `hawk` processes a command starts
//! ([`Children`]: the world and agents of `hawk run`, the floor agents of `hawk bench`).

use anyhow::Context;
use nix::sys::resource::{getrlimit, setrlimit, Resource};
use nix::sys::signal::{kill, Signal};
use nix::unistd::Pid;
use std::ffi::OsString;
use std::process::{Command, ExitStatus, Stdio};
use std::time::{Duration, Instant};

/// Soft RLIMIT_NOFILE up to the hard limit: every iceoryx2 port maps shared-memory segments,
/// and the world of a 64-UAV run holds a few hundred of them. Failing to raise is not fatal:
/// small runs fit the default.
pub fn raise_open_files() {
    if let Ok((soft, hard)) = getrlimit(Resource::RLIMIT_NOFILE) {
        if soft < hard {
            let _ = setrlimit(Resource::RLIMIT_NOFILE, hard, hard);
        }
    }
}

/// After SIGTERM: how long a child may take before SIGKILL.
const TERM_GRACE: Duration = Duration::from_secs(2);
/// How often [`Children::stop_all`] looks whether the children have gone.
const POLL: Duration = Duration::from_millis(10);

/// One started `hawk` process, with its exit status once it has been seen.
pub struct ChildProcess {
    name: String,
    child: std::process::Child,
    status: Option<ExitStatus>,
}

impl ChildProcess {
    /// What it is, for messages (`agent 3`, `world`).
    pub fn name(&self) -> &str {
        &self.name
    }

    /// Its exit status if it has ended (reaped once, remembered after).
    pub fn poll(&mut self) -> std::io::Result<Option<ExitStatus>> {
        if self.status.is_none() {
            self.status = self.child.try_wait()?;
        }
        Ok(self.status)
    }

    /// Blocks until it ends.
    pub fn wait(&mut self) -> std::io::Result<ExitStatus> {
        if let Some(s) = self.status {
            return Ok(s);
        }
        let s = self.child.wait()?;
        self.status = Some(s);
        Ok(s)
    }
}

/// What a run's children are started as, when not this executable: set once by a host whose
/// executable is not a `hawk` (the Python package: `python -m hawkswarm`).
static CHILD_COMMAND: std::sync::OnceLock<Vec<String>> = std::sync::OnceLock::new();

/// Starts every later child as `argv` followed by its own arguments. Once per process: a
/// second, different command is refused.
pub fn set_child_command(argv: Vec<String>) -> Result<(), String> {
    if argv.is_empty() {
        return Err("the child command needs a program".into());
    }
    match CHILD_COMMAND.get() {
        Some(set) if *set == argv => Ok(()),
        Some(set) => Err(format!("the child command is already {set:?}")),
        None => CHILD_COMMAND
            .set(argv)
            .map_err(|_| "the child command was set meanwhile".to_owned()),
    }
}

/// Where and with what a child is started beyond [`Children::spawn`]'s defaults.
#[derive(Debug, Clone, Default)]
pub struct Placed {
    /// The command its line starts with (e.g. `ip netns exec NS`, `taskset -c 1`): one that
    /// runs the rest of the line in place (exec), so that the child stays this process's.
    pub via: Vec<String>,
    /// Variables added to its environment.
    pub env: Vec<(OsString, OsString)>,
}

/// The processes one command started, stopped and reaped on drop if still running, so no
/// child outlives a command that fails or panics.
#[derive(Default)]
pub struct Children {
    procs: Vec<ChildProcess>,
}

impl Children {
    /// Room for `n` children.
    pub fn with_capacity(n: usize) -> Children {
        Children {
            procs: Vec::with_capacity(n),
        }
    }

    /// Starts this same executable (or the [`set_child_command`]) with `args` (stdin closed)
    /// as child `name`; returns its index.
    pub fn spawn(&mut self, name: &str, args: &[OsString]) -> anyhow::Result<usize> {
        self.spawn_in(name, &Placed::default(), args)
    }

    /// As [`Self::spawn`], after `placed.via` (a command that runs the rest of its line in
    /// place, such as `ip netns exec NS`) and with `placed.env` added to its environment.
    pub fn spawn_in(
        &mut self,
        name: &str,
        placed: &Placed,
        args: &[OsString],
    ) -> anyhow::Result<usize> {
        let exe = match CHILD_COMMAND.get() {
            Some(argv) => argv.iter().map(OsString::from).collect(),
            None => vec![std::env::current_exe()
                .context("finding the hawk executable")?
                .into_os_string()],
        };
        let mut line = placed.via.iter().map(OsString::from).chain(exe);
        let program = line.next().context("an empty child command")?;
        let child = Command::new(&program)
            .args(line)
            .args(args)
            .envs(placed.env.iter().map(|(k, v)| (k, v)))
            .stdin(Stdio::null())
            .spawn()
            .with_context(|| format!("starting the {name} process ({})", program.display()))?;
        self.procs.push(ChildProcess {
            name: name.to_owned(),
            child,
            status: None,
        });
        Ok(self.procs.len() - 1)
    }

    /// The pid of child `i`.
    pub fn pid(&self, i: usize) -> u32 {
        self.procs[i].child.id()
    }

    /// The pids of every child, in start order.
    pub fn pids(&self) -> Vec<u32> {
        self.procs.iter().map(|p| p.child.id()).collect()
    }

    /// Child `i`.
    pub fn get_mut(&mut self, i: usize) -> &mut ChildProcess {
        &mut self.procs[i]
    }

    /// Every child, in start order.
    pub fn iter_mut(&mut self) -> impl Iterator<Item = &mut ChildProcess> {
        self.procs.iter_mut()
    }

    /// SIGTERM to every running child, SIGKILL after the grace time, reap all.
    pub fn stop_all(&mut self) {
        for p in &mut self.procs {
            if p.poll().ok().flatten().is_none() {
                if let Ok(pid) = i32::try_from(p.child.id()) {
                    let _ = kill(Pid::from_raw(pid), Signal::SIGTERM);
                }
            }
        }
        let until = Instant::now() + TERM_GRACE;
        while Instant::now() < until
            && self
                .procs
                .iter_mut()
                .any(|p| p.poll().ok().flatten().is_none())
        {
            std::thread::sleep(POLL);
        }
        for p in &mut self.procs {
            if p.poll().ok().flatten().is_none() {
                let _ = p.child.kill();
                p.status = p.child.wait().ok();
            }
        }
    }
}

impl Drop for Children {
    fn drop(&mut self) {
        self.stop_all();
    }
}

/// An exit status in words: `exit code 2`, `signal 9`.
pub fn describe(status: ExitStatus) -> String {
    use std::os::unix::process::ExitStatusExt;
    match (status.code(), status.signal()) {
        (Some(c), _) => format!("exit code {c}"),
        (None, Some(s)) => format!("signal {s}"),
        _ => "unknown status".to_owned(),
    }
}

/// What `n` agent processes of one run (or of the floor) need of the operating system,
/// checked before any is started, so that a run too large for this machine fails at once
/// with a message naming the limit instead of dying in iceoryx2 mid-startup.
///
/// Open files: every iceoryx2 port keeps its shared-memory segments and sockets open, about
/// 15 per agent in the world process and 6 per peer in each agent (measured at N = 32: 467
/// and 173); the soft RLIMIT_NOFILE is raised to the hard one ([`raise_open_files`]), and
/// the hard one too where the process may (root). Shared memory: the radio's data segments
/// (N senders × N − 1 receivers × `radio_samples` frames of `radio_bytes`) and the ticks'
/// and reports' dominate; twice that must be free in `/dev/shm`.
pub fn check_capacity(
    n: usize,
    radio_bytes: usize,
    radio_samples: usize,
    tick_bytes: usize,
) -> anyhow::Result<()> {
    let need_files = (16 * n + 128) as u64;
    if let Ok((soft, hard)) = getrlimit(Resource::RLIMIT_NOFILE) {
        if hard < need_files && setrlimit(Resource::RLIMIT_NOFILE, need_files, need_files).is_err()
        {
            anyhow::bail!(
                "{n} agents need about {need_files} open files in the world process, but the \
                 hard limit (RLIMIT_NOFILE, `ulimit -Hn`) is {hard}: raise it or run fewer agents"
            );
        }
        if soft < need_files.max(hard) {
            raise_open_files();
        }
    }
    let shm =
        (n as u64) * (n.saturating_sub(1) as u64) * (radio_samples as u64) * radio_bytes as u64
            + (n as u64) * 8 * (tick_bytes as u64 + 1024);
    if let Ok(fs) = nix::sys::statvfs::statvfs("/dev/shm") {
        let free = fs.blocks_available() * fs.fragment_size();
        if free < 2 * shm {
            anyhow::bail!(
                "{n} agents need about {} MiB of shared memory, but /dev/shm has {} MiB free: \
                 free or enlarge it (mount -o remount,size=…) or run fewer agents",
                (2 * shm) >> 20,
                free >> 20
            );
        }
    }
    Ok(())
}
