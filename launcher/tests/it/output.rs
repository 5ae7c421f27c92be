//! The output modules against a synthetic run: CSVs parse back bit-exact, plots are PNGs.

use std::path::PathBuf;

use hawk_model::msg::{ObjectKind, Telemetry, WorldRow};
use hawk_output::{
    render_all, write_agents_csv, write_world_csv, AgentsCsv, PlotOptions, AGENT_COLUMNS,
    WORLD_COLUMNS,
};
use proptest::prelude::*;

const AGENTS_HEADER: &str = "t,tick,id,x,y,z,vx,vy,vz,V,chi,gamma,anchor,target,tx,ty,tz,tvx,tvy,tvz,u_pn_x,u_pn_y,u_pn_z,u_pp_x,u_pp_y,u_pp_z,u_t_x,u_t_y,u_t_z,u_nom_x,u_nom_y,u_nom_z,u_safe_x,u_safe_y,u_safe_z,u_x,u_y,u_z,n_x,n_f,mu,h,psi,threat,threat_weight,peer,t_go,t_go_hat,safety_active,threat_active,peer_active,safety_saturated,cbba_converged";

/// A telemetry row whose 37 float fields are `f` in column order (t first).
fn telemetry(
    f: &[f64; 37],
    tick: u64,
    id: u32,
    ints: (i32, i32, i32),
    flags: [bool; 5],
) -> Telemetry {
    let v = |i: usize| [f[i], f[i + 1], f[i + 2]];
    Telemetry {
        t: f[0],
        tick,
        id,
        pos: v(1),
        vel: v(4),
        speed: f[7],
        chi: f[8],
        gamma: f[9],
        anchor: ints.0,
        target: ints.1,
        target_pos: v(10),
        target_vel: v(13),
        // Not a column of agents.csv: the writer must ignore it.
        anchor_pos: v(16),
        u_pn: v(16),
        u_pp: v(19),
        u_t: v(22),
        u_nom: v(25),
        u_safe: v(28),
        u: v(31),
        n_x: f[34],
        n_f: f[35],
        mu: f[36],
        h: f[0] * 0.5,
        psi: -f[7],
        threat: ints.2,
        threat_weight: f[3] / 7.0,
        peer: ints.0,
        t_go: f[1] + 1.0,
        t_go_hat: f[2] / 3.0,
        safety_active: flags[0],
        threat_active: flags[3],
        peer_active: flags[4],
        safety_saturated: flags[1],
        cbba_converged: flags[2],
    }
}

/// The row's values in `agents.csv` column order, as the test expects them written.
fn expected_fields(r: &Telemetry) -> Vec<String> {
    let f = |x: f64| format!("F{}", x.to_bits());
    let mut out = vec![f(r.t), r.tick.to_string(), r.id.to_string()];
    out.extend(r.pos.iter().chain(&r.vel).map(|x| f(*x)));
    out.extend([f(r.speed), f(r.chi), f(r.gamma)]);
    out.extend([r.anchor.to_string(), r.target.to_string()]);
    for v in [
        &r.target_pos,
        &r.target_vel,
        &r.u_pn,
        &r.u_pp,
        &r.u_t,
        &r.u_nom,
        &r.u_safe,
        &r.u,
    ] {
        out.extend(v.iter().map(|x| f(*x)));
    }
    out.extend([f(r.n_x), f(r.n_f), f(r.mu), f(r.h), f(r.psi)]);
    out.push(r.threat.to_string());
    out.push(f(r.threat_weight));
    out.push(r.peer.to_string());
    out.extend([f(r.t_go), f(r.t_go_hat)]);
    for b in [
        r.safety_active,
        r.threat_active,
        r.peer_active,
        r.safety_saturated,
        r.cbba_converged,
    ] {
        out.push(if b { "1" } else { "0" }.into());
    }
    out
}

/// Parses a CSV line the way a reader would: floats to their bits, the rest as text.
fn parsed_fields(line: &str, float_cols: &[usize]) -> Vec<String> {
    line.split(',')
        .enumerate()
        .map(|(i, s)| {
            if float_cols.contains(&i) {
                let x: f64 = s
                    .parse()
                    .unwrap_or_else(|e| panic!("column {i} {s:?}: {e}"));
                format!("F{}", x.to_bits())
            } else {
                s.to_string()
            }
        })
        .collect()
}

fn agent_float_cols() -> Vec<usize> {
    let ints = ["tick", "id", "anchor", "target", "threat", "peer"];
    let flags = [
        "safety_active",
        "threat_active",
        "peer_active",
        "safety_saturated",
        "cbba_converged",
    ];
    (0..AGENT_COLUMNS.len())
        .filter(|&i| !ints.contains(&AGENT_COLUMNS[i]) && !flags.contains(&AGENT_COLUMNS[i]))
        .collect()
}

fn finite_f64() -> impl Strategy<Value = f64> {
    use proptest::num::f64::{NEGATIVE, NORMAL, POSITIVE, SUBNORMAL, ZERO};
    POSITIVE | NEGATIVE | NORMAL | SUBNORMAL | ZERO
}

#[test]
fn agents_header_is_exact() {
    let mut buf = Vec::new();
    write_agents_csv(&mut buf, &[]).unwrap();
    assert_eq!(
        String::from_utf8(buf).unwrap(),
        format!("{AGENTS_HEADER}\n")
    );
    assert_eq!(AGENT_COLUMNS.join(","), AGENTS_HEADER);
}

#[test]
fn world_csv_header_and_rows() {
    let rows = [
        WorldRow {
            tick: 3,
            t: 0.03,
            kind: ObjectKind::Threat,
            id: 2,
            pos: [1.0 / 3.0, -2e-310, 1e300],
            vel: [0.1, 0.2, -0.0],
            alive: false,
        },
        WorldRow {
            tick: 4,
            t: 0.04,
            kind: ObjectKind::Target,
            id: 0,
            pos: [0.0; 3],
            vel: [10.0, -10.0, 0.0],
            alive: true,
        },
    ];
    let mut buf = Vec::new();
    write_world_csv(&mut buf, &rows).unwrap();
    let text = String::from_utf8(buf).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    assert_eq!(lines[0], "t,tick,kind,id,x,y,z,vx,vy,vz,alive");
    assert_eq!(lines[0], WORLD_COLUMNS.join(","));
    assert_eq!(lines.len(), 3);
    let floats = [0usize, 4, 5, 6, 7, 8, 9];
    for (line, r) in lines[1..].iter().zip(&rows) {
        let got = parsed_fields(line, &floats);
        let kind = if r.kind == ObjectKind::Threat {
            "threat"
        } else {
            "target"
        };
        let f = |x: f64| format!("F{}", x.to_bits());
        let mut want = vec![f(r.t), r.tick.to_string(), kind.into(), r.id.to_string()];
        want.extend(r.pos.iter().chain(&r.vel).map(|x| f(*x)));
        want.push(if r.alive { "1" } else { "0" }.into());
        assert_eq!(got, want);
    }
}

proptest! {
    #[test]
    fn agents_csv_round_trips_bit_exact(
        floats in proptest::collection::vec(finite_f64(), 37),
        tick in any::<u64>(),
        id in any::<u32>(),
        ints in (-1i32..100, -1i32..100, -1i32..100),
        flags in any::<[bool; 5]>(),
    ) {
        let f: [f64; 37] = floats.try_into().unwrap();
        let rows = [telemetry(&f, tick, id, ints, flags), Telemetry::default()];
        let mut out = AgentsCsv::new(Vec::new()).unwrap();
        for r in &rows {
            out.row(r).unwrap();
        }
        let text = String::from_utf8(out.finish().unwrap()).unwrap();
        let lines: Vec<&str> = text.lines().collect();
        prop_assert_eq!(lines.len(), 3);
        prop_assert_eq!(lines[0], AGENTS_HEADER);
        let cols = agent_float_cols();
        for (line, r) in lines[1..].iter().zip(&rows) {
            prop_assert_eq!(parsed_fields(line, &cols), expected_fields(r));
        }
    }
}

/// A plausible run: UAVs closing on a target group from an arc (one of them flying west, so
/// its heading crosses ±180°), threats head-on, targets drifting.
fn synthetic_run(n_uav: u32, ticks: u64) -> (Vec<Telemetry>, Vec<WorldRow>) {
    let dt = 0.01;
    let horizon = ticks.max(1) as f64 * dt;
    let mut agents = Vec::new();
    let mut world = Vec::new();
    for tick in 0..ticks {
        let t = tick as f64 * dt;
        let s = t / horizon;
        for i in 0..n_uav {
            let bearing = (i as f64) * 0.5 - 0.3;
            let r0 = 20_000.0 + 500.0 * i as f64;
            let start = [
                r0 * bearing.cos(),
                r0 * bearing.sin(),
                -2000.0 - 200.0 * i as f64,
            ];
            let goal = [100.0 * i as f64, -50.0 * i as f64, -1000.0];
            let weave = 800.0 * (std::f64::consts::PI * s).sin() * (1.0 + i as f64 * 0.2);
            let pos = [
                start[0] + (goal[0] - start[0]) * s - weave * bearing.sin(),
                start[1] + (goal[1] - start[1]) * s + weave * bearing.cos(),
                start[2] + (goal[2] - start[2]) * s,
            ];
            let vel = [
                (goal[0] - start[0]) / horizon,
                (goal[1] - start[1]) / horizon,
                (goal[2] - start[2]) / horizon,
            ];
            let speed = (vel[0] * vel[0] + vel[1] * vel[1] + vel[2] * vel[2]).sqrt();
            let u = [(3.0 * t).sin() * 20.0, (2.0 * t).cos() * 15.0, -5.0 * s];
            agents.push(Telemetry {
                tick,
                t,
                id: i,
                pos,
                vel,
                speed: speed + 10.0 * (t + i as f64).sin(),
                chi: vel[1].atan2(vel[0]) + 0.2 * (t * 0.5).sin(),
                gamma: 0.05 * (t * 0.3 + i as f64).sin(),
                anchor: i as i32,
                target: if s < 0.05 { -1 } else { i as i32 },
                target_pos: goal,
                target_vel: [7.07, -7.07, 0.0],
                u_nom: u,
                u_safe: if (0.4..0.45).contains(&s) {
                    [0.0, 30.0, 0.0]
                } else {
                    [0.0; 3]
                },
                u,
                n_x: 0.1 * (t).sin(),
                n_f: 1.0 + 0.5 * (t * 0.7).cos(),
                mu: 0.6 * (t * 0.4 + i as f64).sin(),
                threat: -1,
                t_go: (horizon - t) * (1.0 + 0.05 * i as f64 * (1.0 - s)),
                t_go_hat: horizon - t,
                ..Telemetry::default()
            });
        }
        for j in 0..n_uav {
            let bearing = (j as f64) * 0.5 - 0.3;
            let r = 6000.0 - 9000.0 * s;
            world.push(WorldRow {
                tick,
                t,
                kind: ObjectKind::Threat,
                id: j,
                pos: [r * bearing.cos(), r * bearing.sin(), -1500.0],
                vel: [0.0; 3],
                alive: true,
            });
        }
        for k in 0..8u32 {
            let a = k as f64 * 0.785;
            world.push(WorldRow {
                tick,
                t,
                kind: ObjectKind::Target,
                id: k,
                pos: [
                    1200.0 * a.cos() + 7.07 * t,
                    1200.0 * a.sin() - 7.07 * t,
                    -1000.0,
                ],
                vel: [7.07, -7.07, 0.0],
                alive: true,
            });
        }
    }
    (agents, world)
}

fn scratch_dir(tag: &str) -> PathBuf {
    let nanos = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.as_nanos())
        .unwrap_or(0);
    std::env::temp_dir().join(format!("hawk-output-{tag}-{}-{nanos}", std::process::id()))
}

fn assert_pngs(paths: &[PathBuf], min_bytes: u64) {
    let names: Vec<_> = paths
        .iter()
        .map(|p| p.file_name().unwrap().to_string_lossy().into_owned())
        .collect();
    assert_eq!(
        names,
        [
            "fig6_trajectories.png",
            "fig7_states.png",
            "fig8_controls.png",
            "fig9_sync.png"
        ]
    );
    for p in paths {
        let bytes = std::fs::read(p).unwrap();
        assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n", "{}", p.display());
        assert!(
            bytes.len() as u64 > min_bytes,
            "{} is {} bytes",
            p.display(),
            bytes.len()
        );
    }
}

#[test]
fn renders_all_figures_of_a_run() {
    let (agents, world) = synthetic_run(6, 6000);
    let dir = scratch_dir("full");
    let paths = render_all(&dir, &agents, &world, &PlotOptions::default()).unwrap();
    assert_pngs(&paths, 30_000);
    if std::env::var_os("HAWK_KEEP_PLOTS").is_some() {
        eprintln!("plots kept in {}", dir.display());
    } else {
        std::fs::remove_dir_all(&dir).unwrap();
    }
}

#[test]
fn renders_empty_and_single_tick_runs() {
    let small = PlotOptions {
        width: 800,
        height: 500,
        max_points: 100,
    };
    for (tag, ticks) in [("empty", 0), ("one", 1)] {
        let (agents, world) = synthetic_run(3, ticks);
        let dir = scratch_dir(tag);
        let paths = render_all(&dir, &agents, &world, &small).unwrap();
        assert_pngs(&paths, 2_000);
        if std::env::var_os("HAWK_KEEP_PLOTS").is_none() {
            std::fs::remove_dir_all(&dir).unwrap();
        }
    }
}

#[test]
fn rejects_a_tiny_canvas() {
    let opts = PlotOptions {
        width: 10,
        height: 10,
        max_points: 10,
    };
    assert!(render_all(&scratch_dir("tiny"), &[], &[], &opts).is_err());
}
