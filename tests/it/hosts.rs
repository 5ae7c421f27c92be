//! Several hosts for real: the world and the agents in network namespaces on one bridge
//! (`tools/netns/hosts`), host 0 the world's at 192.0.2.1, agents 0–2 on host 1 and 3–5 on
//! host 2, every run keyed. Byte-identity with in-process; one agent host cut mid-run (exactly
//! its UAVs lost, at the tick the missed-ticks rule gives, the others arrive); a flap shorter
//! than the link's lease (bytes unchanged); a stranger's session publishing valid-looking
//! frames (rejected, counted, bytes unchanged); joins without the key or with a wrong one
//! (exit 2, one line); the world's host cut (agents exit within 2 s).
//!
//! Needs root and network namespaces: where they cannot be made, each test says so on stderr
//! and passes without running (`.ci/run` says so too).
#![cfg(feature = "zenoh")]

use crate::common::{self, first_difference, out_dir, summary, WATCHDOG};
use hawk_bus::zenoh::backend::{self as zenoh, Wait};
use hawk_bus::zenoh::{open_client, Endpoint, Link};
use nix::sys::signal::{kill, Signal};
use nix::unistd::Pid;
use serde_json::Value;
use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output, Stdio};
use std::sync::mpsc;
use std::time::{Duration, Instant};

const WORLD_AT: &str = "tcp/192.0.2.1:7447";
/// M of the missed-ticks rule (`hawk_world::LOST_AFTER_MISSED_DEFAULT`).
const M: i64 = hawk_world::LOST_AFTER_MISSED_DEFAULT as i64;
/// The paper's scenario with loss on the radio, as the trials played it.
const PAPER: [&str; 3] = ["configs/paper-4.1.toml", "--drop", "0.2"];
/// Its first 15 s of sim time: where a test needs only a live run to act on and its bytes,
/// not the mission's end (1 500 ticks, several seconds of wall time even with optimised
/// zenoh; a test build's unoptimised zenoh plays the whole mission in about a minute).
const SHORT: [&str; 5] = [
    "configs/paper-4.1.toml",
    "--drop",
    "0.2",
    "--duration",
    "15",
];

/// Namespaces of one test, removed (with whatever still runs in them) when it ends.
struct Hosts {
    name: String,
    key: PathBuf,
}

impl Hosts {
    /// `n` hosts, or None (said on stderr) where namespaces cannot be made. Namespaces a
    /// killed test run left behind (their test process is gone) are removed first.
    fn up(label: char, n: usize) -> Option<Hosts> {
        let check = script().arg("check").output().expect("tools/netns/hosts");
        if !check.status.success() {
            eprintln!("skipped: {}", String::from_utf8_lossy(&check.stdout).trim());
            return None;
        }
        sweep();
        let name = format!("hk-{:x}{label}", std::process::id());
        let _ = script().args(["down", &name]).status();
        let up = script()
            .args(["up", &name, &n.to_string()])
            .output()
            .unwrap();
        assert!(up.status.success(), "{up:?}");
        let key = std::env::temp_dir().join(format!("{name}.key"));
        std::fs::write(&key, "hosts test key 0123456789abcdef\n").unwrap();
        Some(Hosts { name, key })
    }

    fn ns(&self, host: usize) -> String {
        format!("{}-h{host}", self.name)
    }

    /// `hawk ARGS…` on `host`, in its own process group, stderr read line by line.
    fn hawk(&self, host: usize, args: &[&str]) -> Proc {
        let mut c = Command::new("ip");
        c.args(["netns", "exec", &self.ns(host), env!("CARGO_BIN_EXE_hawk")])
            .args(args)
            .current_dir(common::repo());
        Proc::spawn(c)
    }

    fn world(&self, extra: &[&str], out: &Path) -> Proc {
        let key = self.key.to_str().unwrap();
        let mut a = vec!["world"];
        a.extend_from_slice(extra);
        a.extend(["--listen", WORLD_AT, "--key-file", key, "--no-plots"]);
        a.extend(["--out", out.to_str().unwrap()]);
        self.hawk(0, &a)
    }

    /// Agent `id` on host 1 (ids 0–2) or 2 (3–5), telling the world its host's name.
    fn agent(&self, id: u32, extra: &[&str]) -> Proc {
        let host = 1 + id as usize / 3;
        let (ns, id) = (self.ns(host), id.to_string());
        let key = self.key.to_str().unwrap();
        let mut a = vec![
            "agent",
            "--connect",
            WORLD_AT,
            "--id",
            &id,
            "--as-host",
            &ns,
        ];
        a.extend(["--key-file", key]);
        a.extend_from_slice(extra);
        self.hawk(host, &a)
    }

    /// Pulls host `host`'s cable (`up = false`) or plugs it back in.
    fn cable(&self, host: usize, up: bool) {
        let verb = if up { "mend" } else { "cut" };
        let o = script()
            .args([verb, &self.name, &host.to_string()])
            .output()
            .unwrap();
        assert!(o.status.success(), "{o:?}");
    }
}

impl Drop for Hosts {
    fn drop(&mut self) {
        let _ = script().args(["down", &self.name]).status();
        let _ = std::fs::remove_file(&self.key);
    }
}

fn script() -> Command {
    let mut c = Command::new("bash");
    c.arg(common::repo().join("tools/netns/hosts"));
    c
}

/// Removes the namespaces of test processes that are gone (a SIGKILLed `cargo test`).
fn sweep() {
    let list = Command::new("ip").args(["netns", "list"]).output().unwrap();
    for line in String::from_utf8_lossy(&list.stdout).lines() {
        let Some(ns) = line.split_whitespace().next() else {
            continue;
        };
        let Some(rest) = ns.strip_prefix("hk-") else {
            continue;
        };
        let Some((tag, _)) = rest.split_once('-') else {
            continue;
        };
        let pid = tag.get(..tag.len().saturating_sub(1)).unwrap_or("");
        let Ok(pid) = i32::from_str_radix(pid, 16) else {
            continue;
        };
        if kill(Pid::from_raw(pid), None).is_err() {
            let _ = script().args(["down", &format!("hk-{tag}")]).status();
        }
    }
}

/// A hawk process in a namespace: killed and reaped on drop, waited for under the watchdog.
struct Proc {
    child: Child,
    lines: mpsc::Receiver<String>,
}

impl Proc {
    fn spawn(mut c: Command) -> Proc {
        use std::os::unix::process::CommandExt;
        c.stdin(Stdio::null())
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .process_group(0);
        let mut child = c.spawn().expect("ip netns exec");
        let stderr = child.stderr.take().unwrap();
        let (tx, lines) = mpsc::channel();
        std::thread::spawn(move || {
            for line in BufReader::new(stderr).lines().map_while(Result::ok) {
                let _ = tx.send(line);
            }
        });
        Proc { child, lines }
    }

    /// Waits for a line of stderr containing `what`.
    fn wait_for(&self, what: &str) {
        let start = Instant::now();
        loop {
            let left = WATCHDOG.saturating_sub(start.elapsed());
            match self.lines.recv_timeout(left) {
                Ok(line) if line.contains(what) => return,
                Ok(_) => {}
                Err(_) => panic!("never printed {what:?}"),
            }
        }
    }

    /// The exit code (None: a signal) and all of stderr, under the watchdog.
    fn finish(mut self) -> (Option<i32>, String) {
        let start = Instant::now();
        let status = loop {
            if let Some(s) = self.child.try_wait().unwrap() {
                break s;
            }
            if start.elapsed() > WATCHDOG {
                let said: Vec<String> = self.lines.try_iter().collect();
                panic!("watchdog: still running; it said:\n{}", said.join("\n"));
            }
            std::thread::sleep(Duration::from_millis(10));
        };
        // The reader thread ends with the pipe.
        let mut err = Vec::new();
        while let Ok(line) = self.lines.recv_timeout(Duration::from_secs(5)) {
            err.push(line);
        }
        (status.code(), err.join("\n"))
    }

    /// Waits at most `within` for the exit; its code, or None if still running.
    fn exits_within(&mut self, within: Duration) -> Option<Option<i32>> {
        let start = Instant::now();
        while start.elapsed() < within {
            if let Some(s) = self.child.try_wait().unwrap() {
                return Some(s.code());
            }
            std::thread::sleep(Duration::from_millis(5));
        }
        None
    }
}

impl Drop for Proc {
    fn drop(&mut self) {
        let _ = nix::sys::signal::killpg(Pid::from_raw(self.child.id() as i32), Signal::SIGKILL);
        let _ = self.child.wait();
    }
}

/// The same run (`args`: the config, then flags) in-process, for the bytes.
fn in_process(args: &[&str], out: &Path) {
    common::run_mode(args[0], &["--in-process"], &args[1..], out);
}

/// Plays `args` with the world on host 0 and six agents on hosts 1 and 2; `during` acts on
/// the hosts while it plays. Returns the world's exit code.
fn play(hosts: &Hosts, args: &[&str], out: &Path, during: impl FnOnce(&Hosts)) -> Option<i32> {
    play_around(hosts, args, out, |_| {}, during)
}

/// [`play`], with `before` acting on the hosts once the world waits, before any agent starts.
fn play_around(
    hosts: &Hosts,
    args: &[&str],
    out: &Path,
    before: impl FnOnce(&Hosts),
    during: impl FnOnce(&Hosts),
) -> Option<i32> {
    let world = hosts.world(args, out);
    world.wait_for("waiting for 6 agent(s)");
    before(hosts);
    let agents: Vec<Proc> = (0..6).map(|i| hosts.agent(i, &[])).collect();
    world.wait_for("playing");
    during(hosts);
    let (code, err) = world.finish();
    assert!(matches!(code, Some(0 | 1)), "world: {code:?} {err}");
    drop(agents);
    code
}

/// Last tick each agent reported (its last row in agents.csv).
fn last_rows(out: &Path) -> Vec<i64> {
    let text = std::fs::read_to_string(out.join("agents.csv")).unwrap();
    let mut rows = text.lines();
    let head: Vec<&str> = rows.next().unwrap().split(',').collect();
    let col = |name: &str| head.iter().position(|h| *h == name).unwrap();
    let (tick, id) = (col("tick"), col("id"));
    let mut last = vec![-1i64; 6];
    for row in rows {
        let f: Vec<&str> = row.split(',').collect();
        last[f[id].parse::<usize>().unwrap()] = f[tick].parse().unwrap();
    }
    last
}

#[test]
fn three_hosts_play_the_in_process_run_byte_for_byte() {
    let Some(hosts) = Hosts::up('a', 3) else {
        return;
    };
    let (out, reference) = (out_dir("hosts-plain"), out_dir("hosts-plain-ref"));
    // A kill of a remote agent is an order over zenoh: sealed too.
    let mut args = SHORT.to_vec();
    args.extend(["--kill", "4@10"]);
    play(&hosts, &args, &out, |_| {});
    in_process(&args, &reference);
    if let Some(d) = first_difference(&out, &reference) {
        panic!("differs from in-process: {d}");
    }
    let s = summary(&out);
    let want: Vec<String> = (0..6).map(|i| hosts.ns(1 + i / 3)).collect();
    assert_eq!(s["processes"]["agent_hosts"], serde_json::json!(want));
    assert_eq!(s["bus"]["world"]["rejected"], serde_json::json!({}), "{s}");
    assert_eq!(s["uavs"][4]["status"], "lost", "{s}");
    // Remote agents metered as local ones: each by its own account, with its host's name.
    let latency = &s["latency"];
    let agents = latency["agents"].as_array().unwrap();
    assert_eq!(
        agents.len(),
        5,
        "every agent's account but the killed one's: {latency}"
    );
    for a in agents {
        let i = a["id"].as_u64().unwrap() as usize;
        assert_eq!(a["host"], want[i].as_str(), "{a}");
        assert!(a["cpu_per_tick_us"].as_f64() > Some(0.0), "{a}");
        assert!(a["peak_rss_kib"].as_u64() > Some(0), "{a}");
        assert!(a["decide"]["p50"].as_f64() > Some(0.0), "{a}");
    }
    let cpu = &latency["cpu"];
    assert_eq!(cpu["remote_agents_read"], 5, "{cpu}");
    assert_eq!(
        cpu["agents_read"], 0,
        "none of them is on the world's host: {cpu}"
    );
    assert!(
        cpu["remote_agents_per_tick_us"].as_f64() > Some(0.0),
        "{cpu}"
    );
}

/// `--agents-via` for each agent host, round robin: agent i on host 1 + i mod 2.
fn agents_via(hosts: &Hosts) -> Vec<String> {
    (1..3)
        .map(|h| format!("ip netns exec {}", hosts.ns(h)))
        .collect()
}

#[test]
fn hawk_run_and_hawk_bench_start_their_agents_on_other_hosts() {
    let Some(hosts) = Hosts::up('v', 3) else {
        return;
    };
    let via = agents_via(&hosts);
    let (out, reference) = (out_dir("hosts-run"), out_dir("hosts-run-ref"));
    let mut args = vec!["run"];
    args.extend(SHORT);
    args.extend(["--transport", "zenoh"]);
    args.extend(["--listen", "192.0.2.1", "--no-plots", "--quiet"]);
    args.extend(["--out", out.to_str().unwrap()]);
    for v in &via {
        args.extend(["--agents-via", v.as_str()]);
    }
    // From host 0 no agent host is reachable but over the bridge, and a world off loopback
    // refuses to start unkeyed: a run that plays had its agents there, keyed.
    let (code, err) = hosts.hawk(0, &args).finish();
    assert!(matches!(code, Some(0 | 1)), "hawk run: {code:?} {err}");
    in_process(&SHORT, &reference);
    if let Some(d) = first_difference(&out, &reference) {
        panic!("hawk run across hosts differs from in-process: {d}");
    }
    let s = summary(&out);
    assert_eq!(s["bus"]["world"]["rejected"], serde_json::json!({}), "{s}");

    let bench = out_dir("hosts-bench");
    let mut args = vec!["bench", "--transport", "zenoh", "--n", "6", "--quick"];
    args.extend(["--listen", "192.0.2.1", "--out", bench.to_str().unwrap()]);
    for v in &via {
        args.extend(["--agents-via", v.as_str()]);
    }
    let (code, err) = hosts.hawk(0, &args).finish();
    assert_eq!(code, Some(0), "hawk bench: {err}");
    let b: Value =
        serde_json::from_str(&std::fs::read_to_string(bench.join("bench.json")).unwrap()).unwrap();
    assert_eq!(b["listen"], "192.0.2.1", "{b}");
    assert_eq!(b["agents_via"], serde_json::json!(via), "{b}");
    let row = &b["rows"][0];
    assert_eq!(row["transport"], "zenoh", "{row}");
    for leg in ["floor", "runtime"] {
        assert!(row[leg]["ticks_per_s"].as_f64() > Some(0.0), "{leg}: {row}");
        assert!(
            row[leg]["cpu_per_tick_us"].as_f64() > Some(0.0),
            "{leg}: {row}"
        );
    }
    let md = std::fs::read_to_string(bench.join("bench.md")).unwrap();
    assert!(
        md.contains("listened on 192.0.2.1 (keyed)") && md.contains(&via[1]),
        "{md}"
    );
}

#[test]
fn a_flap_shorter_than_the_lease_changes_no_byte() {
    let Some(hosts) = Hosts::up('f', 3) else {
        return;
    };
    let (out, reference) = (out_dir("hosts-flap"), out_dir("hosts-flap-ref"));
    play(&hosts, &SHORT, &out, |h| {
        std::thread::sleep(Duration::from_millis(1500));
        h.cable(2, false);
        std::thread::sleep(Duration::from_millis(500));
        h.cable(2, true);
    });
    in_process(&SHORT, &reference);
    if let Some(d) = first_difference(&out, &reference) {
        panic!("a 0.5 s flap changed the run: {d}");
    }
    let s = summary(&out);
    assert!(
        s["processes"]["deaths"].as_array().unwrap().is_empty(),
        "{s}"
    );
}

#[test]
fn a_cut_host_costs_exactly_its_own_uavs_at_the_tick_the_rule_gives() {
    let Some(hosts) = Hosts::up('c', 3) else {
        return;
    };
    let out = out_dir("hosts-cut");
    // The mission's first 20 s (2 000 ticks, at ~250 ticks/s over a test build's zenoh): the cut 2 s in
    // lands mid-run, and the survivors then fly on for the rest of it.
    let args = [&PAPER[..], &["--duration", "20"]].concat();
    play(&hosts, &args, &out, |h| {
        std::thread::sleep(Duration::from_millis(2000));
        h.cable(2, false);
    });
    let s = summary(&out);
    let last = last_rows(&out);
    let lost: Vec<(i64, i64)> = s["events"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|e| e["kind"] == "lost")
        .map(|e| (e["agent"].as_i64().unwrap(), e["tick"].as_i64().unwrap()))
        .collect();
    eprintln!("last reports {last:?}, lost (agent, tick) {lost:?}, M = {M}");
    let mut lost_ids: Vec<i64> = lost.iter().map(|l| l.0).collect();
    lost_ids.sort();
    assert_eq!(lost_ids, [3, 4, 5], "exactly host 2's UAVs: {lost:?}");
    for (agent, tick) in &lost {
        // Lost when its M-th report in a row is missing: M ticks after its last one.
        assert_eq!(
            *tick,
            last[*agent as usize] + M,
            "agent {agent}: {lost:?}, {last:?}"
        );
    }
    // The other hosts' UAVs flew on to the run's last tick, well after the loss.
    let end = *last.iter().max().unwrap();
    assert!(
        lost.iter().all(|(_, tick)| *tick < end),
        "{lost:?}, {last:?}"
    );
    for i in 0..3 {
        assert_eq!(s["uavs"][i]["status"], "flying", "UAV {i}: {s}");
        assert_eq!(last[i], end, "UAV {i} flew on: {last:?}");
        assert_eq!(s["latency"]["agents"][i]["deadline_misses"], 0, "{s}");
    }
}

#[test]
fn a_stranger_on_the_router_is_rejected_counted_and_changes_no_byte() {
    let Some(hosts) = Hosts::up('r', 3) else {
        return;
    };
    let (out, reference) = (out_dir("hosts-rogue"), out_dir("hosts-rogue-ref"));
    let mut args = SHORT.to_vec();
    args.extend(["--run-id", "rogue-target"]);
    let mut rogue = None;
    play(&hosts, &args, &out, |h| {
        rogue = Some(start_stranger(h, "hosts::stranger", "rogue-target"));
    });
    let (code, err) = rogue.unwrap().finish();
    assert_eq!(code, Some(0), "the stranger: {err}");
    assert!(err.contains("stranger: joined no run"), "{err}");
    in_process(&SHORT, &reference);
    if let Some(d) = first_difference(&out, &reference) {
        panic!("the stranger changed the run: {d}");
    }
    let s = summary(&out);
    eprintln!("what the stranger's frames met: {}", s["bus"]);
    let counted = |v: &Value| v["unauthenticated"].as_u64().unwrap_or(0);
    assert!(counted(&s["bus"]["world"]["rejected"]) > 0, "{}", s["bus"]);
    for cause in ["join_unauthenticated", "join_replayed"] {
        assert!(
            s["bus"]["world"]["rejected"][cause].as_u64() > Some(0),
            "{}",
            s["bus"]
        );
    }
    for a in s["bus"]["agents"].as_array().unwrap() {
        assert!(
            counted(&a["rejected"]) > 0,
            "agent {}: {}",
            a["id"],
            s["bus"]
        );
    }
}

/// A stranger on host 2: this test binary again, running the ignored helper `test` against
/// the world's router and run `run`.
fn start_stranger(hosts: &Hosts, test: &str, run: &str) -> Proc {
    let mut c = Command::new("ip");
    c.args(["netns", "exec", &hosts.ns(2)])
        .arg(std::env::current_exe().unwrap())
        .args(["--exact", test, "--ignored", "--nocapture"])
        .env("HAWK_STRANGER", format!("{WORLD_AT} {run}"));
    Proc::spawn(c)
}

/// In a stranger helper: a session on the router `HAWK_STRANGER` names (its endpoint, then
/// the run), and the run; None when not started as one.
fn stranger_on_the_router() -> Option<(zenoh::Session, String)> {
    let task = std::env::var("HAWK_STRANGER").ok()?;
    let (at, run) = task.split_once(' ').unwrap();
    let endpoint = Endpoint::parse(at).unwrap();
    let session = open_client(&endpoint, Duration::from_secs(10), &Link::new(None)).unwrap();
    Some((session, run.to_owned()))
}

/// Not a test: the stranger of a_stranger_on_the_router_is_rejected_counted_and_changes_no_byte,
/// started by it on another host. A session of
/// its own on the world's router, without the key: every 100 ms it copies every frame of the
/// run it heard back onto the same key as heard (replays, in bursts of old ticks behind the
/// current ones), and every seventh also with its tag torn off (a valid frame of an unkeyed
/// run) and with a wrong tag; ends the run and kills agent 0 with frames of its own; and asks
/// to fly UAV 0 with a made-up proof.
#[test]
#[ignore = "a helper: the stranger of a_stranger_on_the_router_is_rejected_counted_and_changes_no_byte"]
fn stranger() {
    let Some((session, run)) = stranger_on_the_router() else {
        return;
    };
    let run = run.as_str();
    let (tx, heard) = mpsc::channel::<(String, Vec<u8>)>();
    let _sub = session
        .declare_subscriber(format!("hawk/{run}/**"))
        // Not its own copies: it would copy them again, without end.
        .allowed_origin(zenoh::sample::Locality::Remote)
        .callback(move |s| {
            let _ = tx.send((
                s.key_expr().to_string(),
                s.payload().to_bytes().into_owned(),
            ));
        })
        .wait()
        .unwrap();
    // A made-up challenge; then a request for one, answered with a made-up proof.
    let ask = |challenge: Value| -> Value {
        let join = serde_json::json!({
            "protocol": hawk_model::msg::PROTOCOL_VERSION, "id": 0, "run": null, "pid": 1,
            "host": "stranger", "nonce": "00", "challenge": challenge, "proof": "00ff",
        });
        let replies = session
            .get("hawk/join/0")
            .payload(join.to_string())
            .wait()
            .unwrap();
        let mut answer = Value::Null;
        while let Ok(r) = replies.recv() {
            let refusal = r.result().expect_err("the world admitted a stranger");
            answer = serde_json::from_slice(&refusal.payload().to_bytes()).unwrap();
        }
        answer
    };
    assert!(ask("made-up".into())["reason"].is_string());
    let challenge = ask(Value::Null)["challenge"].clone();
    assert!(challenge.is_string(), "no challenge");
    assert!(ask(challenge)["challenge"].is_null());
    eprintln!("stranger: joined no run");
    let token = session
        .liveliness()
        .declare_token(format!("hawk/{run}/alive/agent/3"))
        .wait()
        .unwrap();
    // In bursts, as a stranger that was off the CPU for a while: what it heard in the last
    // 100 ms, every frame again as heard, and every seventh torn and with a wrong tag too.
    let start = Instant::now();
    let mut copied = 0;
    while start.elapsed() < Duration::from_secs(4) {
        std::thread::sleep(Duration::from_millis(100));
        for (key, frame) in heard.try_iter() {
            if key.ends_with("/end") {
                continue;
            }
            copied += 1;
            let mut copies = vec![frame.clone()];
            if copied % 7 == 0 {
                let mut wrong = frame.clone();
                if let Some(last) = wrong.last_mut() {
                    *last ^= 0x5a;
                }
                copies.push(frame[..frame.len().saturating_sub(16)].to_vec());
                copies.push(wrong);
            }
            for bytes in copies {
                session.put(key.as_str(), bytes).wait().unwrap();
            }
        }
    }
    for (key, bytes) in [("end", vec![0u8; 16]), ("kill/0", vec![])] {
        session
            .put(format!("hawk/{run}/{key}"), bytes)
            .wait()
            .unwrap();
    }
    drop(token);
    eprintln!("stranger: copied {copied} frames");
    std::thread::sleep(Duration::from_millis(300));
    let _ = zenoh::Session::close(&session).wait();
}

#[test]
fn a_strangers_presence_tokens_neither_stop_the_start_nor_change_a_byte() {
    let Some(hosts) = Hosts::up('p', 3) else {
        return;
    };
    let (out, reference) = (out_dir("hosts-presence"), out_dir("hosts-presence-ref"));
    let mut args = SHORT.to_vec();
    args.extend(["--run-id", "presence-target"]);
    // The stranger flaps its tokens from before the first agent joins until into the run.
    let mut stranger = None;
    let before = |h: &Hosts| {
        stranger = Some(start_stranger(
            h,
            "hosts::presence_stranger",
            "presence-target",
        ));
        std::thread::sleep(Duration::from_millis(500));
    };
    play_around(&hosts, &args, &out, before, |_| {});
    let (code, err) = stranger.unwrap().finish();
    assert_eq!(code, Some(0), "the stranger: {err}");
    assert!(err.contains("stranger: copied 6 agents' tokens"), "{err}");
    in_process(&SHORT, &reference);
    if let Some(d) = first_difference(&out, &reference) {
        panic!("the stranger's tokens changed the run: {d}");
    }
    let s = summary(&out);
    let rejected = &s["bus"]["world"]["rejected"];
    assert!(
        rejected["presence_unproven"].as_u64() > Some(0),
        "{rejected}"
    );
}

/// The presence stranger of a_strangers_presence_tokens_neither_stop_the_start_nor_change_a_byte:
/// on the world's router (`HAWK_STRANGER`: its endpoint and the run), for 8 s, every 20 ms it
/// declares and drops a token for every agent id — untagged, with a made-up tag — and one
/// for the world; and a copy of every agent's own token once it sees one.
#[test]
#[ignore = "a helper: the stranger of a_strangers_presence_tokens_neither_stop_the_start_nor_change_a_byte"]
fn presence_stranger() {
    let Some((session, run)) = stranger_on_the_router() else {
        return;
    };
    let run = run.as_str();
    let (tx, seen) = mpsc::channel::<String>();
    let _watch = session
        .liveliness()
        .declare_subscriber(format!("hawk/{run}/alive/agent/*/*"))
        .history(true)
        .callback(move |s| {
            if s.kind() == zenoh::sample::SampleKind::Put {
                let _ = tx.send(s.key_expr().to_string());
            }
        })
        .wait()
        .unwrap();
    const MADE_UP: &str = "00ff00ff00ff00ff00ff00ff00ff00ff";
    let mut forged: Vec<String> = (0..6)
        .flat_map(|i| {
            [
                format!("hawk/{run}/alive/agent/{i}"),
                format!("hawk/{run}/alive/agent/{i}/{MADE_UP}"),
            ]
        })
        .collect();
    forged.push(format!("hawk/{run}/alive/world"));
    let mut copied = std::collections::BTreeSet::new();
    let start = Instant::now();
    while start.elapsed() < Duration::from_secs(8) {
        for key in seen.try_iter().filter(|k| !k.ends_with(MADE_UP)) {
            if copied.insert(key.clone()) {
                forged.push(key);
            }
        }
        let tokens: Vec<_> = forged
            .iter()
            .map(|k| {
                session
                    .liveliness()
                    .declare_token(k.as_str())
                    .wait()
                    .unwrap()
            })
            .collect();
        std::thread::sleep(Duration::from_millis(10));
        drop(tokens);
        std::thread::sleep(Duration::from_millis(10));
    }
    eprintln!("stranger: copied {} agents' tokens", copied.len());
    let _ = zenoh::Session::close(&session).wait();
}

#[test]
fn a_join_without_the_key_or_with_a_wrong_one_is_one_line_and_exit_2() {
    let Some(hosts) = Hosts::up('k', 2) else {
        return;
    };
    let out = out_dir("hosts-keys");
    let world = hosts.world(&["configs/smoke.toml", "--ready-timeout", "60"], &out);
    world.wait_for("waiting for 2 agent(s)");
    let wrong = std::env::temp_dir().join(format!("{}.wrong", hosts.name));
    std::fs::write(&wrong, "not the run's key, 0123456789").unwrap();
    let ns = hosts.ns(1);
    for (extra, says) in [
        (vec![], "this run needs the run's key"),
        (
            vec!["--key-file", wrong.to_str().unwrap()],
            "the agent's key is not this run's",
        ),
    ] {
        let mut a = vec!["agent", "--connect", WORLD_AT, "--id", "0"];
        a.extend(extra.iter().copied());
        let mut c = Command::new("ip");
        c.args(["netns", "exec", &ns, env!("CARGO_BIN_EXE_hawk")])
            .args(&a)
            .env_remove(hawk_bus::zenoh::KEY_ENV);
        let o: Output = c.output().unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{a:?}: {err}");
        assert_eq!(err.trim().lines().count(), 1, "{err}");
        assert!(err.contains(says), "{err}");
    }
    let _ = std::fs::remove_file(&wrong);
    drop(world);
    // Off loopback, the world itself refuses to start without a key.
    let o = common::run(&["world", "configs/smoke.toml", "--listen", WORLD_AT]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(
        err.contains("needs a key") && err.contains("--key-file"),
        "{err}"
    );
}

#[test]
fn agents_exit_within_two_seconds_of_their_worlds_host_being_cut() {
    let Some(hosts) = Hosts::up('w', 2) else {
        return;
    };
    let out = out_dir("hosts-world-cut");
    let args = [
        "configs/smoke.toml",
        "--duration",
        "60",
        "--set",
        "init.uav_region.distance=[30000.0, 40000.0]",
    ];
    let world = hosts.world(&args, &out);
    world.wait_for("waiting for 2 agent(s)");
    let mut agents: Vec<Proc> = (0..2).map(|i| hosts.agent(i, &[])).collect();
    world.wait_for("playing");
    std::thread::sleep(Duration::from_millis(300));
    hosts.cable(0, false);
    let cut = Instant::now();
    for a in &mut agents {
        let left = Duration::from_secs(2).saturating_sub(cut.elapsed());
        assert_eq!(
            a.exits_within(left),
            Some(Some(3)),
            "an agent outlived its world's host by 2 s"
        );
    }
    for a in agents {
        let (_, err) = a.finish();
        assert!(err.contains("the world is gone"), "{err}");
    }
}
