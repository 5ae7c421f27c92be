//! hawk-agent's integration tests, one binary: one module per concern.
mod cbba;
mod decide;
mod guidance;
mod methods;
mod safety;
mod selection;
