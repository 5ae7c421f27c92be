//! decide() over arbitrary and singular inputs: every output finite, ‖u‖ ≤ a_max, no panic.
//! Coincident targets, a single target, targets on the UAV, threats inside the danger zone or
//! on the UAV, zero relative velocity, peers on top of the UAV, and empty neighbour sets.

use hawk_agent::decide::{decide, tick, AgentConfig, Memory};
use hawk_model::msg::{CbbaTables, Observation, PeerMessage, Track};
use hawk_model::{Params, SafetyMethod, UavState, Vec3};
use proptest::prelude::*;

/// Coordinates drawn from a coarse grid so that coincidences are frequent.
fn coord() -> impl Strategy<Value = f64> {
    prop_oneof![
        Just(0.0),
        Just(40.0),
        Just(-40.0),
        (-50i32..50).prop_map(|k| k as f64 * 100.0),
        -30_000.0..30_000.0f64,
    ]
}

fn vec3() -> impl Strategy<Value = [f64; 3]> {
    [coord(), coord(), coord()]
}

fn vel() -> impl Strategy<Value = [f64; 3]> {
    prop_oneof![
        Just([0.0, 0.0, 0.0]),
        [-400.0..400.0f64, -400.0..400.0f64, -100.0..100.0f64],
    ]
}

fn method() -> impl Strategy<Value = SafetyMethod> {
    prop::sample::select(hawk_agent::safety::methods::builtin().collect::<Vec<_>>())
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(400))]

    #[test]
    fn decide_is_total(
        own in vec3(),
        speed in 150.0..400.0f64,
        chi in -3.2..3.2f64,
        gamma in -1.4..1.4f64,
        targets in prop::collection::vec((vec3(), vel()), 1..6),
        same_target in any::<bool>(),
        threats in prop::collection::vec((vec3(), vel()), 0..4),
        peers in prop::collection::vec((vec3(), vel(), 0.0..100.0f64), 0..4),
        threat_on_uav in any::<bool>(),
        m in method(),
        ticks in 1usize..4,
    ) {
        let n = 5;
        let p = Params::default();
        let cfg = AgentConfig { id: 0, n_agents: n, dt: 0.01, params: p.clone(), method: m };
        let state = UavState { pos: Vec3::new(own[0], own[1], own[2]), speed, chi, gamma };
        let mut mem = Memory::new(cfg, state);
        let mut targets: Vec<Track> = targets
            .iter()
            .enumerate()
            .map(|(j, (pos, vel))| Track { id: j as u32, pos: *pos, vel: *vel })
            .collect();
        if same_target {
            let first = targets[0];
            for t in &mut targets {
                t.pos = first.pos;
            }
        }
        let mut threats: Vec<Track> = threats
            .iter()
            .enumerate()
            .map(|(j, (pos, vel))| Track { id: j as u32, pos: *pos, vel: *vel })
            .collect();
        if threat_on_uav {
            threats.push(Track { id: 99, pos: own, vel: hawk_model::frame::arr(&state.velocity()) });
        }
        let inbox: Vec<PeerMessage> = peers
            .iter()
            .enumerate()
            .map(|(k, (pos, vel, t_go))| PeerMessage {
                sender: k as u32 + 1,
                tick: 0,
                pos: *pos,
                vel: *vel,
                t_go: *t_go,
                target: (k % targets.len()) as i32,
                target_claim: 1e-4 * k as f64,
                cbba: CbbaTables {
                    generation: 0,
                    winners: vec![-1; n],
                    bids: vec![0.0; n],
                    stamps: vec![0.0; n],
                },
            })
            .collect();
        for k in 0..ticks {
            let obs = Observation {
                tick: k as u64 + 1,
                t: (k + 1) as f64 * 0.01,
                agent: 0,
                targets: targets.clone(),
                threats: threats.clone(),
            };
            let d = decide(&obs, &inbox, &mut mem.clone());
            prop_assert!(d.telemetry.all_finite(), "{:?}", d.telemetry);
            prop_assert!(d.u.norm() <= p.a_uav_max * (1.0 + 1e-9), "‖u‖ = {}", d.u.norm());
            let (r, msg) = tick(&obs, if k == 0 { &[] } else { &inbox }, &mut mem);
            prop_assert!(r.telemetry.all_finite());
            prop_assert!(msg.t_go.is_finite() && msg.target_claim.is_finite());
            prop_assert!(r.next.pos.iter().all(|x| x.is_finite()) && r.next.speed.is_finite());
            prop_assert!(r.next.speed >= p.V_uav_min - 1e-9 && r.next.speed <= p.V_uav_max + 1e-9);
        }
    }
}

/// The stopwatch hears the four stages once each, in order, and the timed decision is the
/// same as the untimed one.
#[test]
fn stopwatch_hears_each_layer_in_order() {
    use hawk_agent::decide::{decide_timed, Layer, Stopwatch};
    struct Laps(Vec<Layer>);
    impl Stopwatch for Laps {
        fn lap(&mut self, l: Layer) {
            self.0.push(l);
        }
    }
    let p = Params::default();
    let cfg = AgentConfig {
        id: 0,
        n_agents: 2,
        dt: 0.01,
        params: p,
        method: SafetyMethod::PROPOSED,
    };
    let state = UavState {
        pos: Vec3::new(-20_000.0, 0.0, -2000.0),
        speed: 300.0,
        chi: 0.0,
        gamma: 0.0,
    };
    let mem = Memory::new(cfg, state);
    let obs = Observation {
        tick: 0,
        t: 0.0,
        agent: 0,
        targets: vec![Track {
            id: 0,
            pos: [0.0, 0.0, -1000.0],
            vel: [7.0, -7.0, 0.0],
        }],
        threats: vec![Track {
            id: 0,
            pos: [-17_000.0, 50.0, -2000.0],
            vel: [-200.0, 0.0, 0.0],
        }],
    };
    let mut laps = Laps(Vec::new());
    let timed = decide_timed(&obs, &[], &mut mem.clone(), &mut laps);
    let plain = decide(&obs, &[], &mut mem.clone());
    assert_eq!(
        laps.0,
        vec![
            Layer::Allocation,
            Layer::Selection,
            Layer::Guidance,
            Layer::Safety
        ]
    );
    assert_eq!(timed, plain);
}

/// A peer on a collision course whose message is lost for a tick is still avoided (its last
/// heard state carried forward), and forgotten after `PEER_HOLD_S`.
#[test]
fn a_dropped_message_does_not_hide_a_conflicting_peer() {
    use hawk_agent::decide::PEER_HOLD_S;
    let p = Params::default();
    let n = 2;
    let cfg = AgentConfig {
        id: 0,
        n_agents: n,
        dt: 0.01,
        params: p.clone(),
        method: SafetyMethod::PROPOSED,
    };
    // Flying +x at 300 m/s toward a target 20 km ahead; the peer 600 m ahead, head-on.
    let state = UavState {
        pos: Vec3::zeros(),
        speed: 300.0,
        chi: 0.0,
        gamma: 0.0,
    };
    let targets = vec![Track {
        id: 0,
        pos: [20_000.0, 0.0, 0.0],
        vel: [0.0; 3],
    }];
    let peer = |tick: u64| PeerMessage {
        sender: 1,
        tick,
        pos: [600.0 - 600.0 * tick as f64 * 0.01, 2.0, 0.0],
        vel: [-300.0, 0.0, 0.0],
        t_go: 60.0,
        target: 0,
        target_claim: 0.0,
        cbba: CbbaTables {
            generation: 0,
            winners: vec![-1; n],
            bids: vec![0.0; n],
            stamps: vec![0.0; n],
        },
    };
    let obs = |k: u64| Observation {
        tick: k,
        t: k as f64 * 0.01,
        agent: 0,
        targets: targets.clone(),
        threats: vec![],
    };
    let mut mem = Memory::new(cfg, state);
    let heard = decide(&obs(1), &[peer(0)], &mut mem);
    assert_eq!(heard.telemetry.peer, 1);
    // Tick 2: the message of tick 1 is lost; the peer is still in the constraint.
    let lost = decide(&obs(2), &[], &mut mem.clone());
    assert_eq!(lost.telemetry.peer, 1, "{:?}", lost.telemetry);
    assert!(lost.telemetry.peer_active);
    // Silent for longer than the hold: forgotten.
    let late = (PEER_HOLD_S / 0.01) as u64 + 2;
    let gone = decide(&obs(late), &[], &mut mem);
    assert_eq!(gone.telemetry.peer, -1);
}
