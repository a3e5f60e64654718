//! The node's tick schedule.

use std::time::Duration;

/// tokio's interval with `MissedTickBehavior::Skip`, so that a late tick
/// runs once and the schedule moves to the next slot (never a burst of
/// catch-up ticks); the gap between two ticks that ran says how many were
/// skipped.
pub struct Ticker {
    interval: tokio::time::Interval,
    last: Option<tokio::time::Instant>,
}

impl Ticker {
    /// A schedule whose first tick is now.
    pub fn new(period: Duration) -> Self {
        Self::starting(tokio::time::Instant::now(), period)
    }

    /// A schedule whose first tick is at `start`.
    pub fn starting(start: tokio::time::Instant, period: Duration) -> Self {
        let mut interval = tokio::time::interval_at(start, period);
        interval.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Skip);
        Ticker {
            interval,
            last: None,
        }
    }

    pub fn period(&self) -> Duration {
        self.interval.period()
    }

    /// Waits for the next slot; returns how many slots were skipped
    /// since the previous tick.
    pub async fn tick(&mut self) -> u64 {
        let at = self.interval.tick().await;
        let skipped = self.last.map_or(0, |prev| {
            let behind = (at - prev).as_secs_f64() / self.period().as_secs_f64();
            (behind.round() as u64).saturating_sub(1)
        });
        self.last = Some(at);
        skipped
    }
}

/// The tick schedule in simulated time (`use_sim_time`), as rclcpp's
/// timers run on a ROS clock: the time is the last `/clock` sample; a tick
/// is due once it reaches the next slot; a jump forward over several slots
/// runs one tick and counts the others as skipped; a jump back restarts the
/// schedule one period after the new time. No `/clock`, no ticks.
#[derive(Clone, Debug)]
pub struct SimTicker {
    period_ns: i64,
    now_ns: Option<i64>,
    next_ns: i64,
    /// The time of the last tick.
    ticked_ns: Option<i64>,
}

/// What a `/clock` sample does to the schedule.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SimTick {
    /// Not yet time.
    Wait,
    /// Tick now, after skipping this many slots.
    Tick { skipped: u64 },
    /// The clock went back by this many nanoseconds; the schedule restarts.
    JumpedBack { by_ns: i64 },
}

impl SimTicker {
    pub fn new(period: Duration) -> Self {
        SimTicker {
            period_ns: period.as_nanos() as i64,
            now_ns: None,
            next_ns: 0,
            ticked_ns: None,
        }
    }

    /// The receive time of a message arriving now. Simulated time stands
    /// still between `/clock` samples, so a message that arrives after the
    /// tick at the same instant is received 1 ns later: replay, which takes
    /// messages up to and including a tick's time into that tick, then sees
    /// the order the node saw.
    pub fn receive_ns(&self) -> i64 {
        let now = self.now_ns();
        if self.ticked_ns == Some(now) {
            now + 1
        } else {
            now
        }
    }

    /// The simulated time (0 before the first `/clock`, as in rclcpp).
    pub fn now_ns(&self) -> i64 {
        self.now_ns.unwrap_or(0)
    }

    pub fn period(&self) -> Duration {
        Duration::from_nanos(self.period_ns as u64)
    }

    /// A new period: the next tick one new period after now.
    pub fn set_period(&mut self, period: Duration) {
        self.period_ns = period.as_nanos() as i64;
        self.next_ns = self.now_ns() + self.period_ns;
    }

    /// The next sample ticks (an activation): the schedule starts again
    /// from the current time.
    pub fn restart(&mut self) {
        self.next_ns = self.now_ns();
    }

    /// A `/clock` sample at `ns`.
    pub fn advance(&mut self, ns: i64) -> SimTick {
        let Some(prev) = self.now_ns.replace(ns) else {
            // The first sample ticks at once, as a wall-clock start does.
            self.next_ns = ns + self.period_ns;
            self.ticked_ns = Some(ns);
            return SimTick::Tick { skipped: 0 };
        };
        if ns < prev {
            self.next_ns = ns + self.period_ns;
            return SimTick::JumpedBack { by_ns: prev - ns };
        }
        if ns < self.next_ns {
            return SimTick::Wait;
        }
        let skipped = ((ns - self.next_ns) / self.period_ns) as u64;
        self.next_ns += (skipped as i64 + 1) * self.period_ns;
        self.ticked_ns = Some(ns);
        SimTick::Tick { skipped }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const P: i64 = 500_000_000;

    #[test]
    fn simulated_time_ticks_on_its_slots_skips_jumps_and_restarts_after_going_back() {
        let mut t = SimTicker::new(Duration::from_millis(500));
        assert_eq!(t.now_ns(), 0);
        assert_eq!(t.receive_ns(), 0);
        assert_eq!(t.advance(10 * P), SimTick::Tick { skipped: 0 });
        assert_eq!(
            t.receive_ns(),
            10 * P + 1,
            "after the tick at the same instant"
        );
        // A clock published every 0.1 s: one tick every five samples.
        let ticks: Vec<SimTick> = (1..=10).map(|k| t.advance(10 * P + k * P / 5)).collect();
        assert_eq!(ticks.iter().filter(|s| **s != SimTick::Wait).count(), 2);
        assert_eq!(ticks[1], SimTick::Wait);
        assert_eq!(t.receive_ns(), 12 * P + 1);
        assert_eq!(t.advance(12 * P + 1000), SimTick::Wait);
        assert_eq!(t.receive_ns(), 12 * P + 1000);
        assert_eq!(ticks[4], SimTick::Tick { skipped: 0 });
        // A stopped clock: the same time again ticks nothing.
        assert_eq!(t.advance(12 * P + 1000), SimTick::Wait);
        // Forward by three and a half periods: one tick, two slots skipped.
        assert_eq!(t.advance(12 * P + 7 * P / 2), SimTick::Tick { skipped: 2 });
        assert_eq!(t.advance(16 * P), SimTick::Tick { skipped: 0 });
        // Back by an hour (a bag played again): the schedule restarts.
        let back = 16 * P - 3_600_000_000_000;
        assert_eq!(
            t.advance(back),
            SimTick::JumpedBack {
                by_ns: 3_600_000_000_000
            }
        );
        assert_eq!(t.advance(back + P - 1), SimTick::Wait);
        assert_eq!(t.advance(back + P), SimTick::Tick { skipped: 0 });
        assert_eq!(t.now_ns(), back + P);
    }
}
