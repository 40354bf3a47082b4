//! Loop statistics gathered without allocating inside the loop: samples go into storage
//! reserved up front and are summarised afterwards.

use std::time::Duration;

/// A fixed-capacity sample store; once full it keeps counting the maximum but stops storing.
#[derive(Debug, Clone)]
pub struct Samples {
    values: Vec<f64>,
    max: f64,
    count: u64,
}

impl Samples {
    /// Reserve room for `capacity` samples, resident before the loop writes them.
    pub fn with_capacity(capacity: usize) -> Self {
        Samples {
            values: super::resident::resident_vec(capacity),
            max: 0.0,
            count: 0,
        }
    }

    /// Add a sample (never allocates).
    pub fn push(&mut self, v: f64) {
        self.count += 1;
        self.max = self.max.max(v);
        if self.values.len() < self.values.capacity() {
            self.values.push(v);
        }
    }

    /// Median, 99th percentile and maximum.
    pub fn summary(&self) -> Summary {
        let mut sorted = self.values.clone();
        sorted.sort_by(f64::total_cmp);
        let at = |q: f64| {
            if sorted.is_empty() {
                0.0
            } else {
                sorted[((sorted.len() - 1) as f64 * q).round() as usize]
            }
        };
        let mean = if sorted.is_empty() {
            0.0
        } else {
            sorted.iter().sum::<f64>() / sorted.len() as f64
        };
        Summary {
            count: self.count,
            mean,
            p50: at(0.5),
            p99: at(0.99),
            max: self.max,
        }
    }
}

/// Summary of a sample set.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Summary {
    /// Samples seen.
    pub count: u64,
    /// Mean of the stored samples.
    pub mean: f64,
    /// Median.
    pub p50: f64,
    /// 99th percentile.
    pub p99: f64,
    /// Largest sample seen.
    pub max: f64,
}

/// Microseconds in a duration, as a float.
pub fn micros(d: Duration) -> f64 {
    d.as_secs_f64() * 1e6
}
