//! End-to-end tests: the daemon over real TCP on the simulated robot, byte by byte where the
//! spec gives frames. One binary, one module per concern.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::indexing_slicing)]

mod audit;
mod bad_input;
mod binary;
mod check;
mod client;
mod descriptors;
mod devices;
mod examples;
mod failsafe;
mod faults;
mod handshakes;
mod hostile;
mod limits;
mod lines;
mod linux;
mod lockout;
mod messages;
mod metrics;
mod ordering;
mod python_package;
mod reload;
mod replay_files;
mod roles;
mod safety;
mod servos;
mod sharing;
mod sim_control;
mod tls;
mod urdf;
