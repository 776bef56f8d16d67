//! [`Participant`]: one process's membership in a run (owns its iceoryx2 node).

use std::rc::Rc;
use std::time::Duration;

use iceoryx2::config::Config;
use iceoryx2::node::{NodeCreationFailure, NodeWaitFailure};
use iceoryx2::prelude::*;

use crate::liveness::Liveness;
use formation_link::ids::{Member, Role, RunId};

use crate::naming::{member_node_name, role_node_name, run_config};

/// Errors of [`Participant::join`].
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum JoinError {
    /// The node name derived from run and role is not a valid iceoryx2 node name.
    #[error("invalid node name {name:?}: {reason}")]
    NodeName {
        /// The rejected name.
        name: String,
        /// iceoryx2's complaint.
        reason: String,
    },
    /// iceoryx2 could not create the node.
    #[error("creating iceoryx2 node {name:?} failed: {source}")]
    Node {
        /// Node name.
        name: String,
        /// iceoryx2 error.
        #[source]
        source: NodeCreationFailure,
    },
}

/// One process's membership in a run: its [`Role`] and its iceoryx2 node (named
/// `<run>/<role>`, created in the run's iceoryx2 domain, see [`run_config`]).
///
/// Open [`Topic`](crate::Topic)s with [`Participant::topic`]. Dropping the participant (and all
/// its topics) releases every iceoryx2 resource of this process; `std::process::exit` would
/// skip that, so return from `main` or drop explicitly before exiting.
///
/// Creating a participant installs iceoryx2's SIGINT/SIGTERM handler: those signals no longer
/// kill the process but make waits return [`RecvError::Terminated`](crate::RecvError), so
/// the process can clean up.
#[derive(Debug)]
pub struct Participant {
    run: RunId,
    role: Role,
    name: String,
    pub(crate) node: Rc<Node<ipc::Service>>,
    full_interval: Duration,
}

impl Participant {
    /// Joins `run` as `role` (node `<run>/<role>`), with iceoryx2's SIGINT/SIGTERM handler
    /// (tools and benchmarks).
    pub fn join(run: &RunId, role: Role) -> Result<Self, JoinError> {
        Self::create(run, role, role_node_name(run, role), SignalHandlingMode::HandleTerminationRequests)
    }

    /// Joins `run` as member `m` (node `<run>/<role>/<instance>`), installing no signal handler:
    /// the runtime owns SIGINT/SIGTERM (a blocking wait returns when a signal arrives).
    pub fn join_member(run: &RunId, m: Member) -> Result<Self, JoinError> {
        Self::create(run, m.role, member_node_name(run, &m), SignalHandlingMode::Disabled)
    }

    fn create(run: &RunId, role: Role, name: String, signals: SignalHandlingMode) -> Result<Self, JoinError> {
        let node_name = NodeName::new(&name)
            .map_err(|e| JoinError::NodeName { name: name.clone(), reason: format!("{e:?}") })?;
        let config = run_config(run);
        let node = NodeBuilder::new()
            .name(&node_name)
            .config(&config)
            .signal_handling_mode(signals)
            .create::<ipc::Service>()
            .map_err(|source| JoinError::Node { name: name.clone(), source })?;
        // Installs the termination handler now rather than at the first wait, so that the
        // behaviour on SIGTERM does not depend on timing.
        let _ = node.wait(Duration::ZERO);
        Ok(Self {
            run: run.clone(),
            role,
            name,
            node: Rc::new(node),
            full_interval: crate::liveness::DEFAULT_FULL_INTERVAL,
        })
    }

    /// Sets the [`Liveness::full_interval`] of every monitor made afterwards (by
    /// [`Participant::liveness`] and by the topics opened afterwards). A full listing reads
    /// every node of the run, so in a run of N processes each listing costs O(N) and all of
    /// them together O(N²) per interval: large runs should list less often (between listings,
    /// peers are checked by pid in `/proc`).
    pub fn with_full_liveness_interval(mut self, interval: Duration) -> Self {
        self.full_interval = interval;
        self
    }

    /// The run joined.
    pub fn run(&self) -> &RunId {
        &self.run
    }

    /// This process's role.
    pub fn role(&self) -> Role {
        self.role
    }

    /// This process's node name (`<run>/agent-3`).
    pub fn node_name(&self) -> &str {
        &self.name
    }

    /// The iceoryx2 configuration of the run.
    pub fn config(&self) -> &Config {
        self.node.config()
    }

    /// A liveness monitor for this run.
    pub fn liveness(&self) -> Liveness {
        let mut l = Liveness::with_config(&self.run, self.node.config().clone());
        l.set_full_interval(self.full_interval);
        l
    }

    /// Whether SIGINT or SIGTERM was received.
    pub fn termination_requested(&self) -> bool {
        termination_requested(&self.node)
    }
}

pub(crate) fn termination_requested(node: &Node<ipc::Service>) -> bool {
    matches!(node.wait(Duration::ZERO), Err(NodeWaitFailure::TerminationRequest))
}
