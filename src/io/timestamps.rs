//! Timestamps of live samples.
//!
//! The rule: when the stream carries the device's clock, time is that clock from its first
//! sample (durations and the rate then follow the device, however fast or slow the bytes
//! arrive; a clock that jumps back more than a second, a reset or wrap, is re-based so time keeps
//! going forward). Without it, time is the host's receive time smoothed against the measured
//! rate: samples in one read are spread at the measured period, and the estimate leans 5 % per
//! sample toward the receive time, so a burst of buffered bytes cannot compress time.

/// Irregularities of a device clock, counted as they are met (the time given stays as the rule
/// says: a reset is re-based, a small step back or a repeat is kept).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct ClockEvents {
    /// Steps back by more than a second: resets or wraps, re-based.
    pub resets: u64,
    /// Steps back by up to a second.
    pub backwards: u64,
    /// Samples with the same device time as the one before.
    pub repeats: u64,
}

/// Gives each live sample its time (see the module's rule).
#[derive(Clone, Debug, Default)]
pub struct Timestamper {
    device_zero: Option<f64>,
    host_zero: Option<f64>,
    last: Option<f64>,
    n: u64,
    events: ClockEvents,
}

impl Timestamper {
    /// Time of a sample with `device_s` (its own clock, if any), received at host time `host_s`.
    pub fn stamp(&mut self, device_s: Option<f64>, host_s: f64) -> f64 {
        let t = match device_s {
            Some(d) => {
                let zero = *self.device_zero.get_or_insert(d);
                let t = d - zero;
                match self.last {
                    Some(last) if t < last - 1.0 => {
                        // Reset or wrap: carry on one period after the last sample.
                        self.events.resets += 1;
                        let period = last / (self.n.max(2) - 1) as f64;
                        self.device_zero = Some(d - (last + period));
                        last + period
                    }
                    Some(last) => {
                        if t < last {
                            self.events.backwards += 1;
                        } else if t == last {
                            self.events.repeats += 1;
                        }
                        t
                    }
                    None => t,
                }
            }
            None => {
                let zero = *self.host_zero.get_or_insert(host_s);
                let host = host_s - zero;
                match self.last {
                    None => 0.0,
                    Some(last) => {
                        let period = if self.n > 1 {
                            last / (self.n - 1) as f64
                        } else {
                            0.0
                        };
                        let predicted = last + period;
                        (predicted + 0.05 * (host - predicted)).max(last)
                    }
                }
            }
        };
        self.last = Some(t);
        self.n += 1;
        t
    }
}

impl Timestamper {
    /// What the device clock did so far.
    pub fn events(&self) -> ClockEvents {
        self.events
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn clock_irregularities_are_counted() {
        let mut ts = Timestamper::default();
        for d in [0.0, 0.01, 0.01, 0.005, 0.02, 0.0, 0.01] {
            ts.stamp(Some(10.0 + d), 0.0);
        }
        ts.stamp(Some(1.0), 0.0);
        let e = ts.events();
        assert_eq!((e.repeats, e.backwards, e.resets), (1, 2, 1), "{e:?}");
    }

    #[test]
    fn device_time_wins_even_in_bursts_and_survives_a_reset() {
        let mut ts = Timestamper::default();
        // 100 samples at 100 Hz arriving all at once on the host.
        let t: Vec<f64> = (0..100)
            .map(|k| ts.stamp(Some(50.0 + k as f64 * 0.01), 3.0))
            .collect();
        assert!((t[99] - 0.99).abs() < 1e-9);
        let after = ts.stamp(Some(0.0), 3.1);
        assert!((after - 1.0).abs() < 1e-9, "{after}");
    }

    #[test]
    fn host_time_is_smoothed_at_the_measured_rate() {
        let mut ts = Timestamper::default();
        let mut last = 0.0;
        // 200 Hz arriving in reads of 10 samples every 50 ms.
        for read in 0..200 {
            let host = read as f64 * 0.05;
            for _ in 0..10 {
                last = ts.stamp(None, host);
            }
        }
        // 2000 samples at 200 Hz span 9.995 s; the receive times end at 9.95 s.
        assert!((last - 9.95).abs() < 0.06, "{last}");
    }
}
