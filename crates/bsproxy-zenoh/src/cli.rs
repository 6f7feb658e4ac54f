//! The command line of `bsproxy-zenoh`, in the library so that its man page and completions
//! are generated from the same definition (`bsproxy-dist`). Its doc comments are the help
//! text clap prints, written for a terminal, so rustdoc's link syntax does not apply to them.

#![allow(rustdoc::broken_intra_doc_links)]

use std::path::PathBuf;

/// Bridge a bsproxy robot's readings to Zenoh (and, with [ros2], to ROS 2).
#[derive(Debug, clap::Parser)]
#[command(name = "bsproxy-zenoh", version, about)]
pub struct Args {
    /// The TOML file: robot, bsproxy, [zenoh], [[stream]]s, [commands], [ros2]. Without one,
    /// the example's: the KHR-2's feet, IMU and joints from 127.0.0.1:9195, a router on
    /// tcp/127.0.0.1:7447, no multicast.
    #[arg(long, value_name = "PATH")]
    pub config: Option<PathBuf>,
    /// The bsproxy daemon: HOST[:PORT] or bsproxy+tls://HOST[:PORT] (replaces the file's).
    #[arg(long, value_name = "ADDR")]
    pub bsproxy: Option<String>,
    /// The Zenoh mode: peer, client or router (replaces the file's).
    #[arg(short, long, value_name = "MODE")]
    pub mode: Option<String>,
    /// An endpoint to listen on, e.g. tcp/127.0.0.1:7447; repeat for several (replace the
    /// file's).
    #[arg(short, long, value_name = "ENDPOINT")]
    pub listen: Vec<String>,
    /// An endpoint to connect to (a router, a peer), e.g. tcp/127.0.0.1:7447; repeat for
    /// several (replace the file's).
    #[arg(short = 'e', long, value_name = "ENDPOINT")]
    pub connect: Vec<String>,
    /// Do not look for peers by multicast, whatever the file says.
    #[arg(long, alias = "no-multicast-scouting")]
    pub no_multicast: bool,
    /// Check the configuration as a start would (flags and file together), say what would be
    /// bridged, and exit: 0 if it would start, 2 with the error if not. Opens nothing.
    #[arg(long)]
    pub check: bool,
    #[command(subcommand)]
    pub command: Option<Command>,
}

/// What `bsproxy-zenoh` does besides bridging.
#[derive(Debug, clap::Subcommand)]
pub enum Command {
    /// List the robots present on the Zenoh network, each with its streams.
    Robots {
        /// An endpoint to connect to (a bridge, a router), e.g. tcp/192.168.1.10:7447; repeat
        /// for several.
        #[arg(short = 'e', long, value_name = "ENDPOINT")]
        connect: Vec<String>,
        /// Do not look for peers by multicast (only the --connect endpoints; the default once
        /// --connect names one).
        #[arg(long, alias = "no-multicast-scouting")]
        no_multicast: bool,
        /// For tls/ endpoints: the directory `bsproxy-cli cert client` made for this peer.
        #[arg(long, value_name = "DIR")]
        tls_dir: Option<PathBuf>,
        /// One JSON object: robot name to its stream keys.
        #[arg(long)]
        json: bool,
    },
}
