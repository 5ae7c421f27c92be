//! Whether a scenario's `init.threat_region.placement = "nominal-path"` threats have been
//! placed yet: the check every engine makes before it plays ([`ensure_resolved`]) and the note
//! an effective scenario file carries once they are ([`resolved_note`]). The placing itself
//! flies the engine, so it is [`crate::pilot`]'s; this half needs nothing but the scenario,
//! which lets the engine ask without depending on the pilot.

use anyhow::bail;
use hawk_model::scenario::{Placement, Scenario};

/// Refuses a scenario whose threats still have to be placed on the nominal paths: playing
/// it would need threats nobody placed.
pub fn ensure_resolved(scenario: &Scenario) -> anyhow::Result<()> {
    if scenario.needs_pilot() {
        bail!(
            "{}: key `init.threat_region.placement`: \"nominal-path\" threats are placed on the seed's no-threat flight, which has not been flown: resolve the scenario first (hawk_engine::pilot::resolve_threats)",
            scenario.origin
        );
    }
    Ok(())
}

/// The comment the effective scenario file starts with when its threats were placed on a
/// pilot flight (`None` otherwise): the states below hold for its `seed` only.
pub fn resolved_note(scenario: &Scenario) -> Option<String> {
    let placed = scenario.init.threat.is_some()
        && scenario.init.threat_region.placement == Placement::NominalPath;
    placed.then(|| {
        format!(
            "# The [[init.threat]] states below were placed on the no-threat flight of seed {} \
             (init.threat_region.placement = \"nominal-path\"): they hold for that seed only,\n\
             # and hawk refuses to play them for another.\n",
            scenario.seed
        )
    })
}
