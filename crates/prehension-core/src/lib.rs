//! The simulated robot, controller and evaluation of Massera, Cangelosi & Nolfi (2007),
//! "Evolution of prehension ability in an anthropomorphic neurorobotic arm".
//!
//! A 27-DOF arm and hand is one Rapier multibody ([`world`]) driven by 14 Hill muscles
//! ([`muscle`]) and a compliant finger servo ([`hand`]); sensors ([`sensors`]) feed a small
//! recurrent network ([`network`]) whose genome is evaluated over 18 trials ([`trial`]) for
//! whole populations on a rayon pool ([`evaluate`]). No file I/O, no printing.

pub mod body;
pub mod config;
pub mod error;
pub mod evaluate;
pub mod hand;
pub mod muscle;
pub mod network;
pub mod script;
pub mod sensors;
pub mod trial;
pub mod world;

pub use config::Config;
pub use error::{CoreError, Result};
