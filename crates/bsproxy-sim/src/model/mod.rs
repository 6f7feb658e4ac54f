//! The models that keep the simulated values alive: a shared clock and noise source, the stance
//! that moves weight between the feet, and the RCB-3's servos and motions.

pub mod motion;
pub mod noise;
pub mod servo;
pub mod stance;
