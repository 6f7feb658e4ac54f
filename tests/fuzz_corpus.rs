//! The fuzz targets' checks, built and run on stable with every test run, so a target cannot
//! rot unbuilt: each over its corpus (`fuzz/corpus/<target>/`, where cargo-fuzz keeps what it
//! found, when there is one) and over a fixed set of inputs made here: the 2007 client's frames,
//! each cut at every length, and a few hundred pseudo-random streams of frames and garbage.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::indexing_slicing)]

#[path = "../fuzz/checks/connection.rs"]
mod connection;
#[path = "../fuzz/checks/replay.rs"]
mod replay;
#[path = "../fuzz/checks/request_decoder.rs"]
mod request_decoder;

use std::path::Path;

/// Frames a 2007 client sends (docs/protocol.md §8), and a few more kinds.
const FRAMES: &[&[u8]] = &[
    &[0x76, 0x00, 0x00],
    &[0x6c, 0x01, 0x01, 0x02],
    &[0x62, 0x02, 0x06, b'h', b'e', b'l', b'l', b'o', 0x00],
    &[0x3f, 0x03, 0x00],
    &[
        0x6f, 0x04, 0x0d, 0x02, 0x10, b'/', b'd', b'e', b'v', b'/', b'i', b'2', b'c', b'/', b'0',
        0x00,
    ],
    &[
        0x6f, 0x06, 0x0e, 0x07, b'/', b'd', b'e', b'v', b'/', b't', b't', b'y', b'U', b'S', b'B',
        b'0', 0x00,
    ],
    &[0x73, 0x07, 0x01, 0x00],
    &[0x21, 0x09, 0x02, 0x00, 0x72],
    &[0x21, 0x0e, 0x03, 0x01, 0x63, 0x01],
    &[0x21, 0x11, 0x06, 0x02, 0xfe, 0x03, 0x40, 0x21, 0x32],
    &[0x21, 0x12, 0x02, 0x02, 0xf0],
    &[0x21, 0x13, 0x02, 0x02, 0x6b],
    &[0x77, 0x14, 0x04, 0x02, 0xf3, 0x01, 0xf4],
    &[0x72, 0x15, 0x02, 0x02, 0x05],
    &[
        0x69, 0x16, 0x09, 0x02, 0x01, 0xc2, b'8', b'N', 0x01, 0x00, 0x00, 0x00,
    ],
    &[0x63, 0x17, 0x01, 0x00],
    &[0x99, 0x18, 0x02, 0xaa, 0xbb],
];

/// A small xorshift: the same inputs every run.
struct Noise(u64);

impl Noise {
    fn next(&mut self) -> u64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        self.0
    }

    /// A stream of whole frames, cut frames and garbage.
    fn stream(&mut self) -> Vec<u8> {
        let mut out = Vec::new();
        for _ in 0..(self.next() % 12) {
            let frame = FRAMES[(self.next() % FRAMES.len() as u64) as usize];
            match self.next() % 4 {
                0 => out.extend((0..self.next() % 16).map(|_| self.next() as u8)),
                1 => out.extend_from_slice(&frame[..(self.next() as usize % frame.len())]),
                _ => out.extend_from_slice(frame),
            }
        }
        out
    }
}

/// Every input: the corpus, the frames cut at every length, and the streams.
fn inputs(target: &str, streams: usize) -> Vec<Vec<u8>> {
    let mut all = Vec::new();
    let corpus = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../fuzz/corpus")
        .join(target);
    if let Ok(entries) = std::fs::read_dir(corpus) {
        for entry in entries.flatten() {
            all.extend(std::fs::read(entry.path()).ok());
        }
    }
    for frame in FRAMES {
        for cut in 0..=frame.len() {
            all.push(frame[..cut].to_vec());
        }
    }
    let mut noise = Noise(0x2007_bead);
    all.extend((0..streams).map(|_| noise.stream()));
    all
}

#[test]
fn the_request_decoder_check_holds_over_its_inputs() {
    for input in inputs("request_decoder", 5_000) {
        // The first byte picks the handle type: try every one.
        for selector in 0..9u8 {
            let mut data = vec![selector];
            data.extend_from_slice(&input);
            request_decoder::check(&data);
        }
    }
}

#[test]
fn the_connection_check_holds_over_its_inputs() {
    for input in inputs("connection", 300) {
        connection::check(&input);
    }
}

/// The files of a directory, none if there is none.
fn files_in(dir: &Path) -> Vec<Vec<u8>> {
    std::fs::read_dir(dir)
        .map(|entries| {
            entries
                .flatten()
                .filter_map(|e| std::fs::read(e.path()).ok())
                .collect()
        })
        .unwrap_or_default()
}

/// The replay check over its seeds (real recordings `bsproxy-foxglove --record` made, kept in
/// `fuzz/seeds/replay/`) and what fuzzing kept, each cut at a spread of lengths and with a
/// spread of bytes flipped, as a truncated or damaged file is.
#[test]
fn the_replay_check_holds_over_its_inputs() {
    let fuzz = Path::new(env!("CARGO_MANIFEST_DIR")).join("../fuzz");
    let seeds = files_in(&fuzz.join("seeds/replay"));
    assert!(
        seeds.len() >= 3,
        "the real recordings in fuzz/seeds/replay are missing"
    );
    for seed in &seeds {
        let summary = bsproxy_sim::replay::scan(std::io::Cursor::new(seed), "seed").unwrap();
        assert!(summary.samples > 20, "{summary:?}");
    }
    let files: Vec<Vec<u8>> = seeds
        .into_iter()
        .chain(files_in(&fuzz.join("corpus/replay")))
        .collect();
    let mut noise = Noise(0x2026_cafe);
    for file in &files {
        replay::check(file);
        for _ in 0..64 {
            let cut = (noise.next() as usize) % (file.len() + 1);
            replay::check(&file[..cut]);
            let mut flipped = file.clone();
            for _ in 0..8 {
                let at = (noise.next() as usize) % flipped.len().max(1);
                if let Some(b) = flipped.get_mut(at) {
                    *b ^= noise.next() as u8;
                }
            }
            replay::check(&flipped);
        }
    }
}
