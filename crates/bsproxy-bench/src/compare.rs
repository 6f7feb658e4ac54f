//! One bsproxy workload against the floor: pairs of back-to-back runs, summarised over rounds.
//! On a shared machine the load drifts over minutes (an A/A test shows it), so each bsproxy
//! run gets its own floor run, the order alternates between rounds so neither side always
//! goes first, and the summary is the median of the rounds.

use std::net::SocketAddr;
use std::time::Duration;

use serde_json::{json, Value};

use crate::load::{self, Workload, WorkloadResult};

/// A floor run and a bsproxy run, back to back.
#[derive(Debug, Clone)]
pub struct Pair {
    pub floor: WorkloadResult,
    pub bsproxy: WorkloadResult,
}

impl Pair {
    /// bsproxy's requests/s as a multiple of the floor's.
    pub fn ratio(&self) -> f64 {
        if self.floor.rps > 0.0 {
            self.bsproxy.rps / self.floor.rps
        } else {
            0.0
        }
    }
}

/// Whether the floor runs first in this round.
pub fn floor_first(round: usize) -> bool {
    round % 2 == 0
}

/// Measures one pair; `round` decides which of the two goes first.
pub async fn pair(
    floor: SocketAddr,
    server: SocketAddr,
    workload: Workload,
    clients: usize,
    duration: Duration,
    round: usize,
) -> Result<Pair, String> {
    let floor_run = || load::run(floor, Workload::Loopback, clients, duration);
    let bsproxy_run = || load::run(server, workload, clients, duration);
    Ok(if floor_first(round) {
        let floor = floor_run().await?;
        let bsproxy = bsproxy_run().await?;
        Pair { floor, bsproxy }
    } else {
        let bsproxy = bsproxy_run().await?;
        let floor = floor_run().await?;
        Pair { floor, bsproxy }
    })
}

/// Every round of one workload at one client count.
#[derive(Debug, Clone)]
pub struct Rounds {
    pub name: &'static str,
    pub key: &'static str,
    pub clients: usize,
    pub pairs: Vec<Pair>,
}

impl Rounds {
    fn median_of(&self, f: impl Fn(&Pair) -> f64) -> f64 {
        median(self.pairs.iter().map(f).collect())
    }

    /// The median ratio over the rounds.
    pub fn ratio(&self) -> f64 {
        self.median_of(Pair::ratio)
    }

    /// The lowest and highest ratio of any round.
    pub fn ratio_range(&self) -> (f64, f64) {
        let ratios = self.pairs.iter().map(Pair::ratio);
        let low = ratios.clone().fold(f64::INFINITY, f64::min);
        let high = ratios.fold(f64::NEG_INFINITY, f64::max);
        (low, high)
    }

    pub fn floor_rps(&self) -> f64 {
        self.median_of(|p| p.floor.rps)
    }

    pub fn rps(&self) -> f64 {
        self.median_of(|p| p.bsproxy.rps)
    }

    pub fn p50_us(&self) -> f64 {
        self.median_of(|p| p.bsproxy.p50_us)
    }

    pub fn p99_us(&self) -> f64 {
        self.median_of(|p| p.bsproxy.p99_us)
    }

    /// Failed requests over every round, the floor's included.
    pub fn failed(&self) -> u64 {
        self.pairs
            .iter()
            .map(|p| p.floor.failed + p.bsproxy.failed)
            .sum()
    }

    pub fn to_json(&self) -> Value {
        let (low, high) = self.ratio_range();
        let rounds: Vec<Value> = self
            .pairs
            .iter()
            .map(|p| json!({ "floor": p.floor.to_json(), "bsproxy": p.bsproxy.to_json(), "vs_floor": p.ratio() }))
            .collect();
        json!({
            "workload": self.key,
            "clients": self.clients,
            "median": { "floor_rps": self.floor_rps(), "rps": self.rps(), "vs_floor": self.ratio(), "p50_us": self.p50_us(), "p99_us": self.p99_us() },
            "vs_floor_range": [low, high],
            "failed": self.failed(),
            "rounds": rounds,
        })
    }
}

/// The median; the mean of the middle two for an even count, 0 for none.
fn median(mut values: Vec<f64>) -> f64 {
    values.sort_by(f64::total_cmp);
    let mid = values.len() / 2;
    match (values.get(mid.wrapping_sub(1)), values.get(mid)) {
        (Some(low), Some(high)) if values.len() % 2 == 0 => (low + high) / 2.0,
        (_, Some(middle)) => *middle,
        _ => 0.0,
    }
}

#[cfg(test)]
mod tests {
    use super::median;

    #[test]
    fn median_of_odd_even_and_no_values() {
        assert_eq!(median(vec![3.0, 1.0, 2.0]), 2.0);
        assert_eq!(median(vec![4.0, 1.0, 3.0, 2.0]), 2.5);
        assert_eq!(median(vec![7.0]), 7.0);
        assert_eq!(median(Vec::new()), 0.0);
    }
}
