//! What every handler shares.

use std::path::PathBuf;

use tokio::sync::watch;

use crate::robot_bridge::RobotBridge;
use crate::runner::Runner;

/// The folders the site is served from.
#[derive(Debug, Clone)]
pub struct SiteDirs {
    /// The folder holding `index.html`.
    pub root: PathBuf,
    /// `web/`: the page's scripts, styles and the wasm bundle.
    pub web: PathBuf,
    /// `worlds/`: the world files.
    pub worlds: PathBuf,
    /// `web/models/`: the shipped inference weights.
    pub models: PathBuf,
}

impl SiteDirs {
    /// The site of a checkout at `root`.
    pub fn at(root: PathBuf) -> Self {
        Self {
            web: root.join("web"),
            worlds: root.join("worlds"),
            models: root.join("web").join("models"),
            root,
        }
    }
}

/// The application state.
#[derive(Clone)]
pub struct AppState {
    /// The training runs.
    pub runner: Runner,
    /// Where the static site lives.
    pub site: SiteDirs,
    /// Turns true when the server starts shutting down; event streams end then.
    pub shutdown: watch::Receiver<bool>,
    /// The robot the server drives, if one is connected.
    pub robot: RobotBridge,
    /// The token every route that changes something needs from off the loopback interface
    /// (`mdrl serve --token`); none: such requests are refused ([`crate::auth::Operator`]).
    pub token: Option<String>,
}
