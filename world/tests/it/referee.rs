//! The referee through the world's public API: reports crafted so that one tick's segment
//! holds a kill, a collision or an arrival, judged on the closest approach within the tick.

use crate::common;

use common::{at, report, straight, target, threat, uav, world, DT, OUTCOME};
use hawk_world::{FailureCause, UavStatus};

const Z: f64 = -1000.0;

fn close(a: f64, b: f64, tol: f64) -> bool {
    (a - b).abs() <= tol
}

#[test]
fn the_nearest_threat_within_the_kill_radius_kills_mid_tick_and_is_expended() {
    // UAV 0 sweeps 200 m in one tick past threat 2 (30 m off its path) and threat 0 (35 m
    // off the other side): both endpoints are > 100 m from either, the closest approach
    // mid-tick is within the 40 m kill radius of both. UAV 1 passes 45 m from threat 1.
    let u0 = uav([-100.0, 0.0, Z]);
    let u1 = uav([0.0, 8000.0, Z]);
    let mut w = world(
        vec![u0, u1],
        vec![target([50_000.0, 0.0, Z])],
        vec![
            threat([0.0, -35.0, Z]),
            threat([0.0, 8045.0, Z]),
            threat([0.0, 30.0, Z]),
        ],
        25,
    );
    w.begin_tick();
    let reports = [report(&w, 0, at(u0, [100.0, 0.0, Z]), 0), straight(&w, 1)];
    let r = w.end_tick(&reports);

    assert_eq!(r.events, vec![(0, UavStatus::Killed)]);
    let killed = &w.uavs()[0];
    assert_eq!(killed.status, UavStatus::Killed);
    assert_eq!(
        killed.killed_by,
        Some(2),
        "the nearer of two threats in range kills"
    );
    let t_kill = killed.end_time.unwrap();
    assert!(
        close(t_kill, 0.5 * DT, 1e-4),
        "killed at {t_kill}, not mid-tick"
    );
    assert!(close(killed.min_threat_distance, 30.0, 0.01));
    // The killed UAV ends the tick where it reported it would be.
    assert_eq!(killed.state.pos.x, 100.0);

    let survivor = &w.uavs()[1];
    assert_eq!(
        survivor.status,
        UavStatus::Flying,
        "45 m is outside the kill radius"
    );
    assert!(survivor.min_threat_distance > OUTCOME.kill_radius);

    // The killer is expended: reported dead and no longer stepped; the other threat that
    // was in range lives on.
    let rows = w.world_rows();
    let alive: Vec<bool> = rows.iter().skip(1).map(|r| r.alive).collect();
    assert_eq!(alive, vec![true, true, false]);
    let expended = w.threats()[2].pos;
    let ticks = w.begin_tick();
    assert_eq!(
        ticks
            .iter()
            .map(|t| t.observation.agent)
            .collect::<Vec<_>>(),
        vec![1],
        "a killed UAV gets no more ticks"
    );
    let moving = w.threats()[0].pos;
    w.end_tick(&[straight(&w, 1)]);
    assert_eq!(w.threats()[2].pos, expended);
    assert_ne!(w.threats()[0].pos, moving);
    assert_eq!(w.failures().killed, 1);
}

#[test]
fn two_uavs_passing_within_the_collision_radius_both_collide() {
    // UAVs 0 and 1 cross head-on 6 m apart mid-tick; UAV 2 flies 14 m from UAV 1's track.
    let u0 = uav([-50.0, 0.0, Z]);
    let u1 = uav([50.0, 6.0, Z]);
    let u2 = uav([0.0, 20.0, Z]);
    let mut w = world(
        vec![u0, u1, u2],
        vec![target([50_000.0, 0.0, Z])],
        vec![],
        25,
    );
    w.begin_tick();
    let reports = [
        report(&w, 0, at(u0, [50.0, 0.0, Z]), 0),
        report(&w, 1, at(u1, [-50.0, 6.0, Z]), 0),
        report(&w, 2, at(u2, [3.0, 20.0, Z]), 0),
    ];
    let r = w.end_tick(&reports);

    assert_eq!(
        r.events,
        vec![(0, UavStatus::Collided), (1, UavStatus::Collided)]
    );
    let (a, b, c) = (&w.uavs()[0], &w.uavs()[1], &w.uavs()[2]);
    assert_eq!((a.collided_with, b.collided_with), (Some(1), Some(0)));
    assert_eq!(a.end_time, b.end_time, "one collision, one instant");
    assert!(close(a.end_time.unwrap(), 0.5 * DT, 1e-12));
    assert!(close(a.min_uav_distance, 6.0, 1e-9));
    assert_eq!(c.status, UavStatus::Flying);
    assert_eq!(c.collided_with, None);
    assert!(close(c.min_uav_distance, 14.0, 1e-9));
    assert!(c.min_uav_distance > OUTCOME.collision_radius);
    assert_eq!(w.failures().collided, 2);
}

#[test]
fn a_uav_arrives_only_at_the_target_it_selected() {
    // UAV 0 passes 5 m from target 0 but selected target 1, far away: no arrival.
    // UAV 1 passes 15 m from target 2, its selection: arrival mid-tick. UAV 2 selected none
    // and flies straight over target 3.
    let u0 = uav([-30.0, 0.0, Z]);
    let u1 = uav([970.0, 0.0, Z]);
    let u2 = uav([-2.0, 3000.0, Z]);
    let mut w = world(
        vec![u0, u1, u2],
        vec![
            target([0.0, 5.0, Z]),
            target([50_000.0, 0.0, Z]),
            target([1000.0, 15.0, Z]),
            target([0.0, 3000.0, Z]),
        ],
        vec![],
        25,
    );
    w.begin_tick();
    let reports = [
        report(&w, 0, at(u0, [30.0, 0.0, Z]), 1),
        report(&w, 1, at(u1, [1030.0, 0.0, Z]), 2),
        report(&w, 2, at(u2, [2.0, 3000.0, Z]), -1),
    ];
    let r = w.end_tick(&reports);

    assert_eq!(r.events, vec![(1, UavStatus::Arrived)]);
    assert!(!r.done);
    let arrived = &w.uavs()[1];
    assert_eq!(arrived.status, UavStatus::Arrived);
    let t = arrived.arrival_time.unwrap();
    assert!(close(t, 0.5 * DT, 1e-4), "arrived at {t}");
    assert_eq!(arrived.end_time, Some(t));
    assert_eq!(w.uavs()[0].status, UavStatus::Flying);
    assert_eq!(w.uavs()[2].status, UavStatus::Flying);
    assert_eq!(w.uavs()[2].arrival_time, None);

    // An arrived UAV is no longer refereed: the next tick judges only the others.
    w.begin_tick();
    let r = w.end_tick(&[straight(&w, 0), straight(&w, 2)]);
    assert!(r.events.is_empty());
    assert_eq!(w.uavs()[1].arrival_time, Some(t));
    assert_eq!(w.arrival_spread(), Some(0.0));
}

/// Two UAVs arrive, 16 m apart (no collision), at targets `(target of 0, target of 1)`;
/// UAV 1 one tick after UAV 0.
fn two_arrivals(targets: (i32, i32)) -> hawk_world::World {
    let u0 = uav([-30.0, 8.0, Z]);
    let u1 = uav([-30.0, -8.0, Z]);
    let mut w = world(
        vec![u0, u1],
        vec![target([0.0, 0.0, Z]), target([400.0, -8.0, Z])],
        vec![],
        25,
    );
    // UAV 1 first gets to 30 m short of its target (for target 1 over target 0, which is not
    // its selection), then crosses it mid-tick: its arrival is exactly one tick after UAV 0's.
    let x = if targets.1 == 0 { -30.0 } else { 370.0 };
    let (near, across) = (at(u1, [x, -8.0, Z]), at(u1, [x + 60.0, -8.0, Z]));
    w.begin_tick();
    let r = w.end_tick(&[
        report(&w, 0, at(u0, [30.0, 8.0, Z]), targets.0),
        report(&w, 1, near, targets.1),
    ]);
    assert_eq!(r.events, vec![(0, UavStatus::Arrived)]);
    w.begin_tick();
    let r = w.end_tick(&[report(&w, 1, across, targets.1)]);
    assert_eq!(r.events, vec![(1, UavStatus::Arrived)]);
    assert!(r.done, "nobody is flying any more");
    w
}

#[test]
fn success_needs_every_uav_at_its_own_target() {
    let w = two_arrivals((0, 1));
    assert!(w.success());
    assert!(w.failures().is_empty());
    assert!(w.shared_targets().is_empty());
    let spread = w.arrival_spread().unwrap();
    assert!(close(spread, DT, 1e-4), "spread {spread}");

    let w = two_arrivals((0, 0));
    assert!(!w.success());
    assert_eq!(w.shared_targets(), vec![(0, vec![0, 1])]);
    let f = w.failures();
    assert_eq!(f.duplicate, 2, "every UAV on a shared target counts");
    assert_eq!(
        f.causes().collect::<Vec<_>>(),
        vec![FailureCause::Duplicate]
    );
}
