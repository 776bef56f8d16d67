//! The network model, applied where a message is received: per directed link a fixed delay
//! plus jitter from a named distribution, independent (Bernoulli) or bursty (Gilbert–Elliott)
//! loss, and scheduled outages, every draw from the link's own stream ([`Rng::for_link`]).
//!
//! A [`Slot`] is what a receiver keeps of one sender: the messages the model still delays, the
//! newest one delivered (by the sender's timestamp), and the link's counts. The single-process
//! model and the real processes use the same `Slot`: a message sent at `t` with model delay `d`
//! is usable from `t + d` on, and never at its own send instant (a zero-delay message is seen at
//! the receiver's next instant, whatever the order in which processes run within one instant).

use formation_scenario::comm::{Endpoint, JitterDistribution, LinkSpec};

use super::rng::Rng;
use super::stats::LinkStats;

/// What the model does with one message.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Fate {
    /// Lost at random (Bernoulli or a Gilbert–Elliott burst).
    Lost,
    /// Lost in a scheduled outage.
    Outage,
    /// Delivered at this time (sender's clock, s).
    Deliver(f64),
}

/// One directed link's model and its random stream.
#[derive(Debug, Clone)]
pub struct LinkModel {
    spec: LinkSpec,
    rng: Rng,
    /// Gilbert–Elliott: in the bad (losing) state.
    bad: bool,
    p_enter: f64,
    p_exit: f64,
}

impl LinkModel {
    /// The model of `from → to` in a run seeded with `seed`.
    pub fn new(spec: &LinkSpec, seed: u64, from: Endpoint, to: Endpoint) -> Self {
        // Gilbert–Elliott with loss 1 in the bad state and 0 in the good one: the stationary
        // loss rate is p_enter / (p_enter + p_exit) = loss, the mean burst 1 / p_exit = burst.
        let (p_enter, p_exit) = match spec.burst {
            Some(b) if spec.loss > 0.0 => (spec.loss / (b * (1.0 - spec.loss)), 1.0 / b),
            _ => (0.0, 1.0),
        };
        Self { spec: spec.clone(), rng: Rng::for_link(seed, from, to), bad: false, p_enter, p_exit }
    }

    /// The link's parameters.
    pub fn spec(&self) -> &LinkSpec {
        &self.spec
    }

    /// Decides the fate of the next message on this link, sent at `t_send`. Every message
    /// takes four draws whatever happens to it, so the streams of two runs stay aligned.
    pub fn admit(&mut self, t_send: f64) -> Fate {
        let (u_state, u_loss, u1, u2) =
            (self.rng.uniform(), self.rng.uniform(), self.rng.uniform(), self.rng.uniform());
        let s = &self.spec;
        let lost = match s.burst {
            Some(_) => {
                self.bad = if self.bad { u_state >= self.p_exit } else { u_state < self.p_enter };
                self.bad
            }
            None => u_loss < s.loss,
        };
        if s.outages.iter().any(|w| t_send >= w[0] && t_send < w[1]) {
            return Fate::Outage;
        }
        if lost {
            return Fate::Lost;
        }
        let x = match s.distribution {
            JitterDistribution::Uniform => u1,
            JitterDistribution::Exponential => -(1.0 - u1).ln(),
            // Box–Muller; u2 ∈ [0, 1) so 1 − u2 ∈ (0, 1].
            JitterDistribution::HalfNormal => {
                ((-2.0 * (1.0 - u2).ln()).sqrt() * (std::f64::consts::TAU * u1).cos()).abs()
            }
        };
        Fate::Deliver(t_send + s.delay + s.jitter * x)
    }
}

/// A message held by a receiver: the sender's timestamp and the payload.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Held<M> {
    /// The sender's timestamp (its sampling instant), s.
    pub t: f64,
    /// The payload.
    pub msg: M,
}

/// What a receiver keeps of one sender over one link.
#[derive(Debug, Clone)]
pub struct Slot<M> {
    model: LinkModel,
    /// Messages the model still delays: (deliver at, message).
    in_flight: Vec<(f64, Held<M>)>,
    latest: Option<Held<M>>,
    /// The link's counts and data ages.
    pub stats: LinkStats,
}

impl<M: Copy> Slot<M> {
    /// An empty slot over `model`, optionally holding `initial` (data everyone knows at the
    /// start: the scenario's initial states).
    pub fn new(model: LinkModel, initial: Option<Held<M>>) -> Self {
        Self { model, in_flight: Vec::with_capacity(16), latest: initial, stats: LinkStats::default() }
    }

    /// A message arrived from the transport (or, single-process, was sent): the model decides
    /// whether and when it becomes usable.
    pub fn receive(&mut self, m: Held<M>) {
        self.stats.received += 1;
        match self.model.admit(m.t) {
            Fate::Lost => self.stats.lost += 1,
            Fate::Outage => self.stats.outage += 1,
            Fate::Deliver(at) => self.in_flight.push((at, m)),
        }
    }

    /// Counts frames the transport lost (a gap in sequence numbers: a receive buffer overwritten).
    pub fn overwritten(&mut self, frames: u64) {
        self.stats.overwritten += frames;
    }

    /// Makes every message due by `now` (delivered at ≤ `now`, sent before `now`) usable; an
    /// older one than the held message is counted late and dropped.
    pub fn release(&mut self, now: f64) {
        let mut k = 0;
        while k < self.in_flight.len() {
            let (at, m) = self.in_flight[k];
            if at <= now && m.t < now {
                // In arrival order, so that several due at once (a real receiver that took a
                // burst) are not counted late among themselves.
                self.in_flight.remove(k);
                match self.latest {
                    Some(l) if l.t >= m.t => self.stats.late += 1,
                    _ => self.latest = Some(m),
                }
            } else {
                k += 1;
            }
        }
    }

    /// The newest usable message.
    pub fn latest(&self) -> Option<&Held<M>> {
        self.latest.as_ref()
    }

    /// The link's model.
    pub fn model(&self) -> &LinkModel {
        &self.model
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn spec(loss: f64, burst: Option<f64>) -> LinkSpec {
        LinkSpec { loss, burst, ..LinkSpec::default() }
    }

    fn losses(m: &mut LinkModel, n: usize) -> Vec<bool> {
        (0..n).map(|k| !matches!(m.admit(k as f64), Fate::Deliver(_))).collect()
    }

    #[test]
    fn loss_rates_and_burst_lengths_are_as_configured() {
        let n = 200_000;
        let (a, b) = (Endpoint::Robot(0), Endpoint::Robot(1));
        let bern = losses(&mut LinkModel::new(&spec(0.2, None), 5, a, b), n);
        let ge = losses(&mut LinkModel::new(&spec(0.2, Some(5.0)), 5, a, b), n);
        let rate = |v: &[bool]| v.iter().filter(|&&l| l).count() as f64 / v.len() as f64;
        let mean_burst = |v: &[bool]| {
            let (mut bursts, mut lost, mut prev) = (0usize, 0usize, false);
            for &l in v {
                if l {
                    lost += 1;
                    if !prev {
                        bursts += 1;
                    }
                }
                prev = l;
            }
            lost as f64 / bursts as f64
        };
        assert!((rate(&bern) - 0.2).abs() < 0.005, "Bernoulli rate {}", rate(&bern));
        assert!((rate(&ge) - 0.2).abs() < 0.01, "Gilbert–Elliott rate {}", rate(&ge));
        assert!((mean_burst(&bern) - 1.25).abs() < 0.03, "Bernoulli bursts {}", mean_burst(&bern));
        assert!((mean_burst(&ge) - 5.0).abs() < 0.25, "Gilbert–Elliott bursts {}", mean_burst(&ge));
    }

    #[test]
    fn delays_follow_their_distribution_and_outages_drop_everything() {
        let (a, b) = (Endpoint::Coordinator, Endpoint::Robot(2));
        for (dist, mean) in [
            (JitterDistribution::Uniform, 0.5),
            (JitterDistribution::Exponential, 1.0),
            (JitterDistribution::HalfNormal, (2.0 / std::f64::consts::PI).sqrt()),
        ] {
            let s = LinkSpec { delay: 0.01, jitter: 0.002, distribution: dist, ..LinkSpec::default() };
            let mut m = LinkModel::new(&s, 9, a, b);
            let n = 100_000;
            let mut sum = 0.0;
            for _ in 0..n {
                let Fate::Deliver(at) = m.admit(1.0) else { panic!("no loss configured") };
                assert!(at >= 1.01, "{dist:?}: never earlier than the fixed delay");
                sum += at - 1.01;
            }
            let got = sum / n as f64 / 0.002;
            assert!(
                (got - mean).abs() < 0.02 * mean.max(1.0),
                "{dist:?}: mean jitter {got} × jitter, want {mean}"
            );
        }
        let s = LinkSpec { outages: vec![[2.0, 3.0]], ..LinkSpec::default() };
        let mut m = LinkModel::new(&s, 1, a, b);
        assert_eq!(m.admit(1.999), Fate::Deliver(1.999));
        assert_eq!(m.admit(2.0), Fate::Outage);
        assert_eq!(m.admit(2.999), Fate::Outage);
        assert_eq!(m.admit(3.0), Fate::Deliver(3.0));
    }

    #[test]
    fn a_slot_keeps_the_newest_and_never_shows_a_message_at_its_own_instant() {
        let s = LinkSpec::default();
        let mut slot = Slot::new(LinkModel::new(&s, 1, Endpoint::Robot(0), Endpoint::Robot(1)), None);
        slot.receive(Held { t: 1.0, msg: 10 });
        slot.release(1.0);
        assert!(slot.latest().is_none(), "sent at 1.0: not usable at 1.0");
        slot.release(1.001);
        assert_eq!(slot.latest().map(|h| h.msg), Some(10));
        // An older message delivered later (reordered by jitter) is late and dropped.
        slot.receive(Held { t: 0.5, msg: 5 });
        slot.release(2.0);
        assert_eq!(slot.latest().map(|h| h.msg), Some(10));
        assert_eq!(slot.stats.late, 1);
    }
}
