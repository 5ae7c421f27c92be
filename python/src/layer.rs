//! A Python callable as a threat layer ([`PyLayer`]), and the `py:module:callable` names the
//! registry resolves by importing the module.
//!
//! The callable is wrapped by `hawkswarm._layer.adapt`, which hands it a `LayerInput` of NumPy
//! arrays and checks what it returns; this side passes plain tuples in and takes back
//! `(u, barrier)`: the command u_ref (3 floats) or `None`, and the constraint against the
//! nearest threat (a₀, a₁, a₂, c, h, weight) or `None`. Whatever goes wrong — an exception,
//! a NaN, a wrong shape — is this thread's fault ([`ThreatLayer::take_fault`]): the agent step
//! fails the run with it, naming the method, the UAV and the tick.

use hawk_agent::safety::constraint::Constraint;
use hawk_agent::safety::layer::Plan;
use hawk_agent::safety::methods;
use hawk_agent::safety::{Barrier, ThreatLayer, ThreatView};
use hawk_model::frame::arr;
use hawk_model::{Params, Vec3};
use pyo3::prelude::*;
use std::cell::RefCell;

thread_local! {
    /// The fault of this thread's last plan. A run decides on one thread, so this is its own.
    static FAULT: RefCell<Option<String>> = const { RefCell::new(None) };
    /// The parameters as a Python dict, made once per run rather than once per decision.
    static PARAMS: RefCell<Option<(Params, Py<PyAny>)>> = const { RefCell::new(None) };
}

/// A Python layer.
pub struct PyLayer {
    /// `hawkswarm._layer.adapt(callable, name)`.
    call: Py<PyAny>,
}

type Row = (u32, f64, f64, f64, f64, f64, f64);
type Answer = (
    Option<(f64, f64, f64)>,
    Option<(f64, f64, f64, f64, f64, f64)>,
);

fn one_line(py: Python<'_>, e: PyErr) -> String {
    let text = e.value(py).to_string();
    let kind = e
        .get_type(py)
        .name()
        .map(|n| n.to_string())
        .unwrap_or_else(|_| "Exception".into());
    let text = text.split_whitespace().collect::<Vec<_>>().join(" ");
    if text.is_empty() {
        kind
    } else {
        format!("{kind}: {text}")
    }
}

fn finite(xs: &[f64]) -> bool {
    xs.iter().all(|x| x.is_finite())
}

impl PyLayer {
    /// `callable` as the layer of method `name`.
    pub fn new(py: Python<'_>, name: &str, callable: Py<PyAny>) -> Result<PyLayer, String> {
        let call = py
            .import("hawkswarm._layer")
            .and_then(|m| m.getattr("adapt"))
            .and_then(|adapt| adapt.call1((callable, name)))
            .map_err(|e| one_line(py, e))?;
        Ok(PyLayer {
            call: call.unbind(),
        })
    }

    fn params(py: Python<'_>, p: &Params) -> Result<Py<PyAny>, String> {
        PARAMS.with(|cache| {
            let mut cache = cache.borrow_mut();
            if let Some((cached, dict)) = cache.as_ref() {
                if cached == p {
                    return Ok(dict.clone_ref(py));
                }
            }
            let json = serde_json::to_string(p).map_err(|e| e.to_string())?;
            let dict = py
                .import("json")
                .and_then(|j| j.getattr("loads"))
                .and_then(|loads| loads.call1((json,)))
                .map_err(|e| one_line(py, e))?
                .unbind();
            *cache = Some((p.clone(), dict.clone_ref(py)));
            Ok(dict)
        })
    }

    fn ask(&self, py: Python<'_>, view: &ThreatView<'_>) -> Result<Plan, String> {
        let row = |id: u32, p: &[f64], w: &[f64]| (id, p[0], p[1], p[2], w[0], w[1], w[2]);
        let threats: Vec<Row> = view
            .threats
            .iter()
            .map(|t| row(t.id, &t.pos, &t.vel))
            .collect();
        let peers: Vec<Row> = view
            .peers
            .iter()
            .map(|t| row(t.id, t.pos.as_slice(), t.vel.as_slice()))
            .collect();
        let params = Self::params(py, view.params)?;
        let args = (
            arr(view.own_pos),
            arr(view.own_vel),
            arr(view.u_nom),
            threats,
            view.nearest.map(|t| t.id),
            peers,
            params,
        );
        let answer: Answer = self
            .call
            .bind(py)
            .call1(args)
            .and_then(|r| r.extract())
            .map_err(|e| one_line(py, e))?;
        let (u, barrier) = answer;
        let u_ref = match u {
            Some((x, y, z)) if finite(&[x, y, z]) => Some(Vec3::new(x, y, z)),
            Some(u) => return Err(format!("returned a non-finite command {u:?}")),
            None => None,
        };
        let barrier = match barrier {
            Some((a0, a1, a2, c, h, weight)) if finite(&[a0, a1, a2, c, h, weight]) => {
                Some(Barrier {
                    constraint: Constraint {
                        a: Vec3::new(a0, a1, a2),
                        c,
                    },
                    h,
                    weight,
                })
            }
            Some(b) => return Err(format!("returned a non-finite constraint {b:?}")),
            None => None,
        };
        Ok(Plan {
            u_ref,
            barrier,
            every_threat: None,
        })
    }
}

impl ThreatLayer for PyLayer {
    fn plan(&self, view: &ThreatView<'_>, _rel: Option<(&Vec3, &Vec3)>) -> Plan {
        Python::attach(|py| match self.ask(py, view) {
            Ok(plan) => plan,
            Err(fault) => {
                FAULT.with(|f| *f.borrow_mut() = Some(fault));
                Plan::default()
            }
        })
    }

    fn take_fault(&self) -> Option<String> {
        FAULT.with(|f| f.borrow_mut().take())
    }
}

/// `py:module:callable`: the callable `callable` of the module `module`, imported on first
/// use (in every agent process of a multi-process run).
fn resolve(name: &str) -> Option<methods::Made> {
    let path = name.strip_prefix("py:")?;
    let Some((module, attr)) = path.rsplit_once(':') else {
        return Some(Err("expected py:module:callable".into()));
    };
    Some(Python::attach(|py| {
        let callable = py
            .import(module)
            .map_err(|e| format!("cannot import module `{module}`: {}", one_line(py, e)))?
            .getattr(attr)
            .map_err(|e| format!("module `{module}` has no `{attr}`: {}", one_line(py, e)))?;
        let layer = PyLayer::new(py, name, callable.unbind())?;
        Ok((
            format!("Python layer {module}.{attr}"),
            Box::new(layer) as Box<dyn ThreatLayer>,
        ))
    }))
}

/// Lets the registry make `py:` names.
pub fn install() {
    methods::set_resolver(resolve);
}
