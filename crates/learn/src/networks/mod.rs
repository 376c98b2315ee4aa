//! The paper's networks (SPEC section 7) as burn `Module` + `Config` pairs.

pub mod conv_trunk;
pub mod ddpg_nets;
pub mod dqn_net;

pub use conv_trunk::{ConvTrunk, ConvTrunkConfig, TRUNK_FEATURES};
pub use ddpg_nets::{Actor, ActorConfig, Critic, CriticConfig};
pub use dqn_net::{DqnNet, DqnNetConfig};
