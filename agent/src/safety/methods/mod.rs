//! The safety methods, one file each, and their registry: the paper's method, the other
//! reading of its worst-case term, its ablation, the baselines of §4.2 and hawk's two methods
//! beyond the paper. Each is a [`ThreatLayer`]; every name a user can give — `--safety`,
//! `--methods`, a scenario's `safety` key, `hawk methods` — is looked up here.
//!
//! A method of hawk's own is a file in this folder and one line of the `builtin!` list below.
//! A method from outside hawk's crates is [`register`]ed by the binary that flies it, before
//! it reads any input (`hawk_launcher::main_with`); agent processes are that same binary, so
//! they find it too.
//!
//! ```
//! use hawk_agent::safety::{methods, ThreatLayer};
//! struct Straight;
//! impl ThreatLayer for Straight {}
//! let m = methods::register("doc-straight", "flies u_nom", Box::new(Straight)).unwrap();
//! assert_eq!(methods::resolve("doc-straight").unwrap(), m);
//! assert!(methods::resolve("no-such").unwrap_err().to_string().contains("proposed"));
//! ```

use crate::safety::layer::ThreatLayer;
use hawk_model::method::BadName;
use hawk_model::SafetyMethod;
use std::sync::RwLock;

/// A method the registry knows: its name, its one-line doc and its threat layer.
#[derive(Clone, Copy)]
pub struct Entry {
    /// The name users give.
    pub method: SafetyMethod,
    /// One line on what it does.
    pub doc: &'static str,
    /// What it runs.
    pub layer: &'static dyn ThreatLayer,
}

impl std::fmt::Debug for Entry {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Entry")
            .field("method", &self.method)
            .field("doc", &self.doc)
            .finish_non_exhaustive()
    }
}

/// hawk's methods, one line each: `module, Type, "name", "doc"`. The order is the reports'
/// and the plots' colours: the paper's first.
macro_rules! builtin {
    ($($module:ident, $ty:ident, $name:literal, $doc:literal;)*) => {
        $(mod $module;)*
        /// hawk's own methods, in the `builtin!` list's order.
        pub const BUILTIN: &[Entry] = &[$(Entry {
            method: SafetyMethod::of($name),
            doc: $doc,
            layer: &$module::$ty,
        }),*];
    };
}

builtin! {
    proposed, Proposed, "proposed", "the paper's VO-CBF (47)-(58), worst case rho*a_thr,max as (54) prints it";
    none, NoThreatLayer, "none", "no threat layer: u_ref = u_nom (the UAV-UAV layer still runs)";
    apf, Apf, "apf", "baseline: artificial potential field repulsion added to u_nom";
    distance_cbf, DistanceCbf, "distance-cbf", "baseline: distance CBF h = |p_r|^2 - rho^2, threat motion ignored";
    vo_cbf_nothreat, VoCbfNothreat, "vo-cbf-nothreat", "ablation: the VO-CBF without the threat-acceleration term";
    vo_cbf_robust, VoCbfRobust, "vo-cbf-robust", "the other reading of (54): a_thr,max*|L_g h| at every state";
    vo_cbf_horizon, VoCbfHorizon, "vo-cbf-horizon", "beyond the paper: the threat term only while the threat can reach within T_h";
    vo_cbf_multi, VoCbfMulti, "vo-cbf-multi", "beyond the paper: every threat that can reach within T_h, one exact QP";
}

/// Methods registered at run time, after [`BUILTIN`].
static ADDED: RwLock<Vec<Entry>> = RwLock::new(Vec::new());

/// Makes the layer of a name nobody registered, on first use: the Python package's, for
/// `py:module:callable`. `None`: not a name it makes; `Some(Err(why))`: its name, but it
/// cannot be made (the module does not import, the callable is missing).
pub type Resolver = fn(&str) -> Option<Made>;

/// What a [`Resolver`] made of a name: the method's one-line doc and its layer, or why not.
pub type Made = Result<(String, Box<dyn ThreatLayer>), String>;

static RESOLVER: RwLock<Option<Resolver>> = RwLock::new(None);

/// Sets the [`Resolver`] of this process.
pub fn set_resolver(resolver: Resolver) {
    *RESOLVER.write().unwrap_or_else(|e| e.into_inner()) = Some(resolver);
}

/// A name the registry does not know; its message lists the known ones.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum Unknown {
    /// Not a name at all.
    #[error("{0}")]
    Name(#[from] BadName),
    /// A name, but no method's.
    #[error("unknown safety method `{name}` (known: {known})")]
    Method {
        /// The name given.
        name: String,
        /// The known names, comma-separated.
        known: String,
    },
    /// A name the [`Resolver`] makes, but could not.
    #[error("safety method `{name}`: {reason}")]
    Unresolved {
        /// The name given.
        name: String,
        /// Why not.
        reason: String,
    },
}

/// Why [`register`] refused a method.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum RegisterError {
    /// Not a name at all.
    #[error("{0}")]
    Name(#[from] BadName),
    /// The name is taken.
    #[error("a safety method named `{0}` is already registered")]
    Taken(String),
}

/// Every method, hawk's first, then the registered ones in the order they came.
pub fn all() -> Vec<Entry> {
    let added = ADDED.read().unwrap_or_else(|e| e.into_inner());
    BUILTIN.iter().chain(added.iter()).copied().collect()
}

/// The entry of `method`, if the registry knows it.
pub fn find(method: SafetyMethod) -> Option<Entry> {
    if let Some(e) = BUILTIN.iter().find(|e| e.method == method) {
        return Some(*e);
    }
    let added = ADDED.read().unwrap_or_else(|e| e.into_inner());
    added.iter().find(|e| e.method == method).copied()
}

/// The known method named `name`.
pub fn resolve(name: &str) -> Result<SafetyMethod, Unknown> {
    let method = SafetyMethod::new(name)?;
    known(method)
}

/// `method` if the registry knows it, or the [`Resolver`] makes it (it is registered then).
pub fn known(method: SafetyMethod) -> Result<SafetyMethod, Unknown> {
    if find(method).is_some() {
        return Ok(method);
    }
    let resolver = *RESOLVER.read().unwrap_or_else(|e| e.into_inner());
    match resolver.and_then(|r| r(method.name())) {
        Some(Ok((doc, layer))) => match register(method.name(), &doc, layer) {
            // Another thread made it first: theirs stands.
            Ok(_) | Err(RegisterError::Taken(_)) => Ok(method),
            Err(RegisterError::Name(e)) => Err(Unknown::Name(e)),
        },
        Some(Err(reason)) => Err(Unknown::Unresolved {
            name: method.name().to_owned(),
            reason,
        }),
        None => Err(Unknown::Method {
            name: method.name().to_owned(),
            known: all()
                .iter()
                .map(|e| e.method.name().to_owned())
                .collect::<Vec<_>>()
                .join(", "),
        }),
    }
}

/// Adds a method by name: from then on every name lookup of this process finds it. The layer
/// and its doc live as long as the process (a method is registered once, at start).
pub fn register(
    name: &str,
    doc: &str,
    layer: Box<dyn ThreatLayer>,
) -> Result<SafetyMethod, RegisterError> {
    let method = SafetyMethod::new(name)?;
    let mut added = ADDED.write().unwrap_or_else(|e| e.into_inner());
    if BUILTIN
        .iter()
        .chain(added.iter())
        .any(|e| e.method == method)
    {
        return Err(RegisterError::Taken(name.to_owned()));
    }
    added.push(Entry {
        method,
        doc: Box::leak(doc.to_owned().into_boxed_str()),
        layer: Box::leak(layer),
    });
    Ok(method)
}

/// A method from outside hawk's crates, to [`register_method`]: a name, one line on what it
/// does, and its threat layer.
pub struct Method {
    name: String,
    doc: String,
    layer: Box<dyn ThreatLayer>,
}

impl Method {
    /// The method `name` (checked when it is registered), running `layer`.
    pub fn new(name: &str, doc: &str, layer: impl ThreatLayer + 'static) -> Method {
        Method {
            name: name.to_owned(),
            doc: doc.to_owned(),
            layer: Box::new(layer),
        }
    }
}

/// [`register`]s `m`.
pub fn register_method(m: Method) -> Result<SafetyMethod, RegisterError> {
    register(&m.name, &m.doc, m.layer)
}

/// The threat layer of `method`; `none`'s for a method the registry does not know, which
/// every input path refuses first ([`resolve`], [`known`]).
pub fn threat_layer(method: SafetyMethod) -> &'static dyn ThreatLayer {
    find(method).map_or(&none::NoThreatLayer, |e| e.layer)
}

/// hawk's own methods' names, in [`BUILTIN`]'s order.
pub fn builtin() -> impl Iterator<Item = SafetyMethod> + Clone {
    BUILTIN.iter().map(|e| e.method)
}
