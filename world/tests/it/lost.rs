//! Missed reports: after M = `lost_after_missed` consecutive ticks without a report an agent
//! is lost (detected at the end of the tick that completed the count), carried on a straight
//! line, not refereed, still on the radio; a report re-admits it.

use crate::common;

use common::{report, straight, threat, uav, world, DT};
use hawk_model::msg::{AgentReport, AgentTick};
use hawk_model::scenario::Scenario;
use hawk_model::{dynamics, Params, UavState, Vec3};
use hawk_world::{
    TickResult, UavStatus, World, WorldConfig, WorldEvent, WorldEventKind,
    LOST_AFTER_MISSED_DEFAULT,
};

const Z: f64 = -1000.0;

fn step(
    w: &mut World,
    reports: impl Fn(&World) -> Vec<AgentReport>,
) -> (Vec<AgentTick>, TickResult) {
    let ticks = w.begin_tick();
    let r = reports(w);
    (ticks, w.end_tick(&r))
}

fn straight_on(s: &UavState, ticks: usize) -> UavState {
    (0..ticks).fold(*s, |s, _| {
        dynamics::step(&s, &Vec3::zeros(), DT, &Params::default())
    })
}

#[test]
fn a_silent_agent_is_lost_after_m_ticks_and_readmitted_when_it_reports() {
    const M: u32 = 3;
    let u1 = uav([0.0, 2000.0, Z]);
    let mut w = world(vec![uav([0.0, 0.0, Z]), u1], vec![], vec![], M);
    let only_0 = |w: &World| vec![straight(w, 0)];

    for k in 0..M - 1 {
        let (_, r) = step(&mut w, only_0);
        assert!(r.events.is_empty(), "tick {k}: lost before M misses");
        assert_eq!(w.uavs()[1].status, UavStatus::Flying);
    }
    let (_, r) = step(&mut w, only_0);
    assert_eq!(r.events, vec![(1, UavStatus::Lost)]);
    let lost_at = M as f64 * DT;
    assert_eq!(
        w.events(),
        &[WorldEvent {
            tick: u64::from(M - 1),
            t: lost_at,
            agent: 1,
            kind: WorldEventKind::Lost,
        }]
    );
    assert_eq!(w.uavs()[1].end_time, Some(lost_at));
    assert_eq!(w.flying(), vec![0], "the world stops waiting for it");
    assert_eq!(w.on_air(), vec![0, 1], "but its airframe is still there");
    assert!(!r.done);

    // Lost: flown straight, no further events, still on the radio as a receiver; it sends
    // nothing because it reports nothing.
    for _ in 0..2 {
        let (ticks, r) = step(&mut w, only_0);
        assert!(r.events.is_empty());
        let agents: Vec<u32> = ticks.iter().map(|t| t.observation.agent).collect();
        assert_eq!(agents, vec![0, 1]);
        assert_eq!(ticks[1].deliver_from, vec![0]);
        assert!(ticks[0].deliver_from.is_empty());
    }
    let silent = 5;
    assert_eq!(w.uavs()[1].state, straight_on(&u1, silent));
    assert_eq!(w.uavs()[1].status, UavStatus::Lost);

    // It reports again: re-admitted at the start of that tick, its reported state taken.
    let back = w.tick();
    let next = straight_on(&w.uavs()[1].state, 1);
    let (_, r) = step(&mut w, |w| vec![straight(w, 0), report(w, 1, next, -1)]);
    assert_eq!(r.events, vec![(1, UavStatus::Flying)]);
    assert_eq!(
        w.events().last(),
        Some(&WorldEvent {
            tick: back,
            t: back as f64 * DT,
            agent: 1,
            kind: WorldEventKind::Readmitted,
        })
    );
    assert_eq!(w.uavs()[1].status, UavStatus::Flying);
    assert_eq!(w.uavs()[1].end_time, None);
    assert_eq!(w.uavs()[1].state, next);
    assert_eq!(w.flying(), vec![0, 1]);

    // The count started again from zero: M − 1 misses keep it flying, the M-th loses it.
    for _ in 0..M - 1 {
        let (_, r) = step(&mut w, only_0);
        assert!(r.events.is_empty());
    }
    let (_, r) = step(&mut w, only_0);
    assert_eq!(r.events, vec![(1, UavStatus::Lost)]);
    assert_eq!(w.events().len(), 3);
}

#[test]
fn a_report_with_a_non_finite_state_counts_as_missed() {
    let u0 = uav([0.0, 0.0, Z]);
    let mut w = world(vec![u0], vec![], vec![], 1);
    let mut bad = u0;
    bad.pos.x = f64::NAN;
    let (_, r) = step(&mut w, |w| vec![report(w, 0, bad, -1)]);
    assert_eq!(r.events, vec![(0, UavStatus::Lost)]);
    assert_eq!(
        w.uavs()[0].state,
        straight_on(&u0, 1),
        "flown straight, not to NaN"
    );
    assert!(r.done, "a lost agent alone keeps nothing going");
}

#[test]
fn a_lost_uav_is_not_refereed() {
    // UAV 1's straight path runs 1 m past a threat; with M = 1 it is lost in the very tick
    // it would pass it, so the referee does not judge it.
    let u1 = uav([0.0, 2000.0, Z]);
    let mut w = world(
        vec![uav([0.0, 0.0, Z]), u1],
        vec![],
        vec![threat([1.5, 2001.0, Z])],
        1,
    );
    let (_, r) = step(&mut w, |w| vec![straight(w, 0)]);
    assert_eq!(r.events, vec![(1, UavStatus::Lost)]);
    let lost = &w.uavs()[1];
    assert_eq!(lost.killed_by, None);
    assert_eq!(lost.min_threat_distance, f64::MAX, "not even measured");
    assert!(w.world_rows()[0].alive, "the threat was not expended");
}

#[test]
fn mark_lost_takes_the_same_path_as_missed_reports() {
    let mut w = world(
        vec![uav([0.0, 0.0, Z]), uav([0.0, 2000.0, Z])],
        vec![],
        vec![],
        25,
    );
    step(&mut w, |w| vec![straight(w, 0), straight(w, 1)]);
    w.mark_lost(1);
    assert_eq!(w.uavs()[1].status, UavStatus::Lost);
    assert_eq!(w.events()[0].kind, WorldEventKind::Lost);
    assert_eq!(w.events()[0].t, w.time());
    w.mark_lost(1);
    assert_eq!(
        w.events().len(),
        1,
        "no effect on an agent that is not flying"
    );
    let (_, r) = step(&mut w, |w| vec![straight(w, 0), straight(w, 1)]);
    assert_eq!(r.events, vec![(1, UavStatus::Flying)]);
}

#[test]
fn a_silent_agent_holds_its_last_command_only_when_asked() {
    let u0 = uav([0.0, 0.0, Z]);
    let p = Params::default();
    let turn = Vec3::new(0.0, 20.0, 0.0);
    for hold in [false, true] {
        let mut w = world(vec![u0], vec![], vec![], 25);
        w.hold_missing_commands(hold);
        let first = dynamics::step(&u0, &turn, DT, &p);
        step(&mut w, |w| {
            let mut r = report(w, 0, first, -1);
            r.telemetry.u = [turn.x, turn.y, turn.z];
            vec![r]
        });
        step(&mut w, |_| vec![]);
        let held = if hold { turn } else { Vec3::zeros() };
        assert_eq!(
            w.uavs()[0].state,
            dynamics::step(&first, &held, DT, &p),
            "hold {hold}"
        );
    }
}

#[test]
fn a_paper_scenario_whose_agents_all_fall_silent_ends_when_the_last_is_lost() {
    // The world as the engine builds it from paper-4.1.
    let text = include_str!("../../../configs/paper-4.1.toml");
    let s = Scenario::from_toml_str(text, "configs/paper-4.1.toml").unwrap();
    let cfg = WorldConfig::of_scenario(&s, s.duration, s.seed);
    let mut w = World::new(cfg, &s.initial_state(s.seed));
    let n = w.uavs().len();
    for _ in 0..LOST_AFTER_MISSED_DEFAULT - 1 {
        let (_, r) = step(&mut w, |_| vec![]);
        assert!(!r.done);
    }
    let (_, r) = step(&mut w, |_| vec![]);
    assert!(
        r.done,
        "nobody is flying: the run ends long before its duration"
    );
    assert_eq!(r.events.len(), n);
    assert!(r.events.iter().all(|&(_, st)| st == UavStatus::Lost));
    assert_eq!(w.failures().missed as usize, n);
    assert_eq!(w.failures().label(), "missed");
}
