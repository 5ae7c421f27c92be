//! The method registry: every name a user can give is looked up here, a registered method is
//! flown by name, and names are refused with the known ones listed.

use hawk_agent::safety::methods::{self, Method, RegisterError, Unknown};
use hawk_agent::safety::{filter, Barrier, SafetyInput, ThreatLayer, ThreatView};
use hawk_model::msg::Track;
use hawk_model::{Params, SafetyMethod, Vec3};

/// A layer that always pushes the command straight up (z-down: −z), whatever the threat.
struct Climb;

impl ThreatLayer for Climb {
    fn barrier(&self, _view: &ThreatView<'_>, _p_r: &Vec3, _v_r: &Vec3) -> Option<Barrier> {
        Some(Barrier {
            constraint: hawk_agent::safety::constraint::Constraint {
                a: Vec3::new(0.0, 0.0, -1.0),
                c: -5.0,
            },
            h: 1.0,
            weight: 0.0,
        })
    }
}

#[test]
fn the_builtin_methods_start_with_the_papers_and_hawks_eight() {
    // A method added to the list later comes after these; the reports keep their order.
    let names: Vec<String> = methods::builtin().map(|m| m.name().to_owned()).collect();
    assert_eq!(
        names[..8],
        [
            "proposed",
            "none",
            "apf",
            "distance-cbf",
            "vo-cbf-nothreat",
            "vo-cbf-robust",
            "vo-cbf-horizon",
            "vo-cbf-multi"
        ]
    );
    for e in methods::BUILTIN {
        assert!(!e.doc.is_empty(), "{} has no doc", e.method);
        assert_eq!(methods::resolve(e.method.name()).unwrap(), e.method);
    }
}

#[test]
fn a_registered_method_is_flown_by_name() {
    let m = methods::register_method(Method::new("test-climb", "climbs", Climb)).unwrap();
    assert_eq!(methods::resolve("test-climb").unwrap(), m);
    assert!(methods::all()
        .iter()
        .any(|e| e.method == m && e.doc == "climbs"));
    let own = Vec3::zeros();
    let vel = Vec3::new(200.0, 0.0, 0.0);
    let threats = [Track {
        id: 0,
        pos: [3000.0, 0.0, 0.0],
        vel: [-300.0, 0.0, 0.0],
    }];
    let input = SafetyInput {
        own_pos: &own,
        own_vel: &vel,
        u_nom: &Vec3::zeros(),
        threats: &threats,
        peers: &[],
        t_go: f64::INFINITY,
    };
    let out = filter(m, &input, &Params::default());
    // ψ = −u_z − 5 ≥ 0: the smallest correction of u_nom = 0 is u_z = −5.
    assert!(
        (out.u - Vec3::new(0.0, 0.0, -5.0)).norm() < 1e-12,
        "{:?}",
        out.u
    );
    assert_ne!(
        out.u,
        filter(SafetyMethod::NONE, &input, &Params::default()).u
    );
}

#[test]
fn names_are_refused_with_the_known_ones_listed() {
    match methods::resolve("no-such-method") {
        Err(Unknown::Method { name, known }) => {
            assert_eq!(name, "no-such-method");
            assert!(known.starts_with("proposed, none, apf"), "{known}");
        }
        other => panic!("{other:?}"),
    }
    assert!(matches!(methods::resolve(""), Err(Unknown::Name(_))));
    assert!(matches!(
        methods::resolve("two words"),
        Err(Unknown::Name(_))
    ));
    assert_eq!(
        methods::register_method(Method::new("proposed", "again", Climb)),
        Err(RegisterError::Taken("proposed".into()))
    );
    assert!(matches!(
        methods::register_method(Method::new("bad name", "x", Climb)),
        Err(RegisterError::Name(_))
    ));
}
