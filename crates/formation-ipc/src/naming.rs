//! Names of a run's iceoryx2 resources.
//!
//! Every iceoryx2 resource of a run is tied to its [`RunId`] twice:
//!
//! * service names are `formation/<run>/<topic>` ([`service_name`]) and node names are
//!   `<run>/<member>` ([`member_node_name`]: `<run>/agent-3/<instance>`, `<run>/coordinator/<instance>`)
//!   or `<run>/<role>` ([`role_node_name`], for tools and benchmarks);
//! * every participant of a run uses the iceoryx2 [`Config`] returned by [`run_config`], whose
//!   file prefix ([`file_prefix`]) contains the run id. iceoryx2 prefixes *every* file it creates
//!   (shared memory in `/dev/shm`, node and service files under `/tmp/iceoryx2/`) with it, so a
//!   run is its own iceoryx2 domain: concurrent runs cannot see or disturb each other, node
//!   listing only visits this run's nodes, and leftovers of a run are recognisable by name.

use formation_link::ids::{Member, Role, RunId};
use iceoryx2::config::Config;
use iceoryx2::prelude::{FileName, SemanticString};

/// Name of the iceoryx2 service carrying `topic` in `run`: `formation/<run>/<topic>`.
///
/// The topic is validated when a [`Topic`](crate::Topic) is opened, not here.
pub fn service_name(run: &RunId, topic: &str) -> String {
    format!("formation/{run}/{topic}")
}

/// The iceoryx2 file prefix used by all participants of `run`: `iox2_fm_<run>.`
///
/// The trailing `.` cannot occur in a [`RunId`], so the prefix of one run is never a prefix of
/// another run's prefix.
pub fn file_prefix(run: &RunId) -> String {
    format!("iox2_fm_{run}.")
}

/// The iceoryx2 configuration every participant of `run` must use: the global iceoryx2
/// configuration with the file prefix replaced by [`file_prefix`].
pub fn run_config(run: &RunId) -> Config {
    let mut config = Config::global_config().clone();
    // A RunId is at most 32 safe ASCII characters, so the prefix is always a valid file name.
    if let Ok(prefix) = FileName::new(file_prefix(run).as_bytes()) {
        config.global.prefix = prefix;
    }
    config
}

/// The node name of a member of `run`: `<run>/<role>/<instance>`.
pub fn member_node_name(run: &RunId, m: &Member) -> String {
    format!("{run}/{}", m.name())
}

/// The node name of a bare role in `run`: `<run>/agent-<i>` or `<run>/coordinator` (tools and
/// benchmarks that take part without a membership).
pub fn role_node_name(run: &RunId, role: Role) -> String {
    format!("{run}/{role}")
}

/// The member a node name of `run` belongs to, if it is one.
pub fn member_of(run: &RunId, node_name: &str) -> Option<Member> {
    node_name.strip_prefix(run.as_str())?.strip_prefix('/').and_then(Member::parse)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names() {
        let run = RunId::new("r1").unwrap();
        assert_eq!(service_name(&run, "state"), "formation/r1/state");
        assert_eq!(role_node_name(&run, Role::Agent(3)), "r1/agent-3");
        assert_eq!(role_node_name(&run, Role::Coordinator), "r1/coordinator");
        let m = Member { role: Role::Agent(3), instance: 0xab };
        assert_eq!(member_node_name(&run, &m), "r1/agent-3/00000000000000ab");
        assert_eq!(member_of(&run, &member_node_name(&run, &m)), Some(m));
        assert_eq!(member_of(&run, "r1/agent-3"), None);
        assert_eq!(member_of(&RunId::new("r2").unwrap(), &member_node_name(&run, &m)), None);
        assert_eq!(file_prefix(&run), "iox2_fm_r1.");
        assert_eq!(run_config(&run).global.prefix.as_bytes(), b"iox2_fm_r1.");
    }
}
