//! What the real-time coordinator takes from its inputs at each instant, without waiting:
//! records (into the robots' tracks), uplinks (into the model's slots, Methods I and III) and
//! status frames (the agents' final reports and failures; late hellos are refused).

use formation_core::method::Uplink;

use super::super::{Coordinator, End};
use crate::agent::realtime::accept_gap;
use formation_link::fault::PeerFault;
use formation_link::ids::Role;
use formation_link::protocol::agent_to_coordinator::{LoopReport, Status};
use formation_link::protocol::coordinator_to_agent::Control;
use formation_link::transport::CoordinatorLink;
use formation_sampled::network::Held;
use formation_sampled::resample::{kinematics_of, Track};

impl Coordinator<'_, '_> {
    /// Every record that has arrived, into the robots' tracks.
    pub(super) fn take_records(
        &mut self,
        link: &mut dyn CoordinatorLink,
        tracks: &mut [Track],
    ) -> Result<(), End> {
        let n = self.n();
        loop {
            match link.recv_record(&mut self.inbox) {
                Ok(true) => {}
                Ok(false) => return Ok(()),
                Err(e) => return Err(self.transport_end(e.to_string())),
            }
            let (h, m) = match self.codec.open_record(&self.inbox) {
                Ok(v) => v,
                Err(e) => {
                    formation_link::protocol::note_ignored(&mut self.ignored, "rec", &self.inbox, &e);
                    continue;
                }
            };
            let r = h.sender as usize;
            if r >= n || self.members[r].instance != Some(h.instance) {
                continue;
            }
            let bad = |what: String| End::Peer {
                robot: Some(r),
                step: None,
                message: PeerFault::Protocol { role: Role::Agent(r as u32), what }.describe(&self.sc.names),
            };
            let gap = accept_gap(&mut self.seq_rec[r], h.instance, h.seq)
                .map_err(|want| bad(format!("record {} where {want} was next (replayed)", h.seq)))?;
            self.records_lost[r] += gap;
            tracks[r].push(m.t, kinematics_of(&m.state[..(m.len as usize).min(m.state.len())]));
        }
    }

    /// Every uplink that has arrived (Methods I and III), into the model's slots.
    pub(super) fn take_uplinks(&mut self, link: &mut dyn CoordinatorLink) -> Result<(), End> {
        let n = self.n();
        let Some(model) = self.model.as_mut() else { return Ok(()) };
        for j in 0..n {
            loop {
                match link.recv_up(j as u32, &mut self.inbox) {
                    Ok(true) => {}
                    Ok(false) => break,
                    Err(e) => {
                        return Err(End::Peer {
                            robot: None,
                            step: None,
                            message: format!("the coordinator's transport failed: {e}"),
                        })
                    }
                }
                let (h, m) = match self.codec.open_up(&self.inbox) {
                    Ok(v) => v,
                    Err(e) => {
                        formation_link::protocol::note_ignored(&mut self.ignored, "up", &self.inbox, &e);
                        continue;
                    }
                };
                if h.sender as usize != j || self.members[j].instance != Some(h.instance) {
                    continue;
                }
                let names = &self.sc.names;
                let gap = accept_gap(&mut self.seq_up[j], h.instance, h.seq).map_err(|want| End::Peer {
                    robot: Some(j),
                    step: None,
                    message: PeerFault::Protocol {
                        role: Role::Agent(j as u32),
                        what: format!("uplink {} where {want} was next (replayed)", h.seq),
                    }
                    .describe(names),
                })?;
                let slot = &mut model.slots[j];
                slot.overwritten(gap);
                slot.receive(Held { t: m.t, msg: Uplink { q: m.q, a: m.a, b: m.b } });
            }
        }
        Ok(())
    }

    /// Status frames: the agents' final reports and failures; late hellos are refused.
    pub(super) fn take_status(
        &mut self,
        link: &mut dyn CoordinatorLink,
        loops: &mut [Option<LoopReport>],
    ) -> Result<(), End> {
        let n = self.n();
        loop {
            match link.recv_status(&mut self.inbox) {
                Ok(true) => {}
                Ok(false) => return Ok(()),
                Err(e) => return Err(self.transport_end(e.to_string())),
            }
            let (h, st) = match self.codec.open_status(&self.inbox) {
                Ok(v) => v,
                Err(e) => {
                    formation_link::protocol::note_ignored(&mut self.ignored, "status", &self.inbox, &e);
                    continue;
                }
            };
            let r = h.sender as usize;
            if r >= n || self.members[r].instance != Some(h.instance) {
                if let Status::Hello(hello) = &st {
                    let reason = "the run has started".to_string();
                    let c = Control::Refused { robot: hello.robot, instance: hello.instance, reason };
                    self.send_control(link, &c)?;
                }
                continue;
            }
            let _ = accept_gap(&mut self.seq_status[r], h.instance, h.seq);
            match st {
                Status::Measured(rep) => loops[r] = Some(rep),
                Status::Done(rep) => self.reports[r] = Some(rep),
                Status::Failed { step, t, cause, .. } => {
                    let name = &self.sc.names[r];
                    self.failures.push((
                        r,
                        step,
                        format!("robot {r} ({name}) failed at its instant {step}, t = {t:.6} s: {cause}"),
                    ));
                }
                Status::Peer { step, fault, .. } => self.faults.push((r, step, fault)),
                Status::Hello(_) | Status::Request(_) => {}
            }
        }
    }
}
