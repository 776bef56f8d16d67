//! Names a scenario gives (the scenario's, each robot's): they end up unquoted in CSV headers
//! (`A.x`), in file and folder names and in logs, so they are kept to a safe character set and
//! length, and robot names are looked up and checked for duplicates in linear time.

use std::collections::HashMap;

/// Longest name accepted.
pub const NAME_MAX: usize = 64;

/// What is wrong with `name` as a robot's or scenario's name, if anything.
pub fn name_problem(name: &str) -> Option<String> {
    if name.is_empty() {
        return Some("is empty".into());
    }
    if name.len() > NAME_MAX {
        return Some(format!("is {} bytes long, at most {NAME_MAX} are allowed", name.len()));
    }
    if let Some(ch) = name.chars().find(|c| !(c.is_ascii_alphanumeric() || matches!(c, '-' | '_'))) {
        return Some(format!("{name:?} contains {ch:?}"));
    }
    None
}

/// The fix for a name with a problem.
pub const NAME_FIX: &str = "use 1 to 64 letters, digits, '-' and '_'";

/// Robot names by index, with the position of each name (built once, O(n)).
#[derive(Debug, Clone, Default)]
pub struct NameIndex {
    index: HashMap<String, usize>,
}

impl NameIndex {
    /// Indexes `names`; returns the index and, for every name used before, its position and
    /// the position of its first use.
    pub fn new(names: &[String]) -> (Self, Vec<(usize, usize)>) {
        let mut index = HashMap::with_capacity(names.len());
        let mut dups = Vec::new();
        for (k, n) in names.iter().enumerate() {
            match index.get(n.as_str()) {
                Some(&first) => dups.push((k, first)),
                None => {
                    index.insert(n.clone(), k);
                }
            }
        }
        (Self { index }, dups)
    }

    /// The position of the robot called `name`.
    pub fn position(&self, name: &str) -> Option<usize> {
        self.index.get(name).copied()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_are_safe_and_bounded() {
        assert_eq!(name_problem("A-1_b"), None);
        for bad in ["", "a,b", "a\nb", "a b", "ä", "a.b", "\"A\""] {
            assert!(name_problem(bad).is_some(), "{bad:?}");
        }
        assert!(name_problem(&"x".repeat(NAME_MAX)).is_none());
        assert!(name_problem(&"x".repeat(NAME_MAX + 1)).unwrap().contains("at most 64"));
    }

    #[test]
    fn duplicates_are_found_in_one_pass() {
        let mut names: Vec<String> = (0..100_000).map(|k| format!("R{k}")).collect();
        names.push("R7".into());
        let (ix, dups) = NameIndex::new(&names);
        assert_eq!(dups, [(100_000, 7)]);
        assert_eq!(ix.position("R99999"), Some(99_999));
        assert_eq!(ix.position("nobody"), None);
    }
}
