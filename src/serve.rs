//! `trilimb serve`: the explorer (docs/serve.md) on the scenarios named.

use crate::InputError;
use anyhow::Result;
use trilimb_backends::scenario::Scenario;
use trilimb_serve::{App, Config, Limits, ServeError};

pub fn serve(scenarios: &[String], host: &str, port: u16) -> Result<()> {
    let limits = Limits::default();
    let config = Config {
        host: host.to_string(),
        port,
    };
    config.address().map_err(|e| InputError(e.to_string()))?;
    let app = if scenarios.is_empty() {
        App::builtin(limits)?
    } else {
        let loaded = scenarios
            .iter()
            .map(|s| Scenario::load(s))
            .collect::<Result<Vec<_>, _>>()?;
        App::new(loaded, limits).map_err(|e| match e {
            ServeError::DuplicateName(_) | ServeError::NoScenario => {
                anyhow::Error::new(InputError(e.to_string()))
            }
            e => e.into(),
        })?
    };
    trilimb_serve::run(app, &config, |at| {
        if at.token.is_some() {
            eprintln!(
                "trilimb serve: WARNING: listening beyond loopback ({host}): anyone who can reach \
                 this port and has the token in the URL below can run computations here"
            );
        }
        eprintln!("trilimb serve: open {} (Ctrl-C stops)", at.url);
        println!("{}", at.url);
    })?;
    Ok(())
}
