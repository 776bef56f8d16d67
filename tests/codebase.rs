//! Rules of the codebase that a grep can check (each was a defect once): one set of exit
//! statuses, no unexplained sleeps in the agent and the coordinator, one FNV-1a, no iceoryx2 in
//! the runtime, no silenced exhaustiveness, and a formation-ipc README that lists the crate's
//! actual modules.

use std::path::{Path, PathBuf};

use formation_tests::repo;

/// Every `.rs` file under `dir`.
fn rust_files(dir: &Path) -> Vec<PathBuf> {
    let mut out = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap_or_else(|e| panic!("{}: {e}", d.display())).flatten() {
            let p = e.path();
            if p.is_dir() {
                if p.file_name().is_some_and(|n| n != "target") {
                    stack.push(p);
                }
            } else if p.extension().is_some_and(|x| x == "rs") {
                out.push(p);
            }
        }
    }
    out.sort();
    out
}

fn read(p: &Path) -> String {
    std::fs::read_to_string(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

/// Lines of `text` outside `//` comments that contain `needle`.
fn code_lines_with<'a>(text: &'a str, needle: &str) -> Vec<&'a str> {
    text.lines().filter(|l| !l.trim_start().starts_with("//") && l.contains(needle)).collect()
}

#[test]
fn exit_statuses_are_one_set_of_constants() {
    // The command line: main.rs dispatches, cli/ holds each command.
    for f in rust_files(&repo().join("crates/formation/src")) {
        for l in code_lines_with(&read(&f), "ExitCode::from(") {
            let arg = l.split("ExitCode::from(").nth(1).unwrap_or_default();
            assert!(
                !arg.starts_with(|c: char| c.is_ascii_digit()),
                "a bare exit status in {}: {l}",
                f.display()
            );
        }
    }
    let mut defined = Vec::new();
    for f in rust_files(&repo().join("crates")) {
        for l in code_lines_with(&read(&f), "const EXIT_") {
            defined.push(format!("{}: {l}", f.display()));
        }
    }
    assert!(
        defined.iter().all(|d| d.contains("formation-runtime/src/lib.rs")),
        "exit statuses defined outside formation-runtime: {defined:#?}"
    );
    assert!(defined.len() >= 6, "{defined:#?}");
}

#[test]
fn the_agent_and_the_coordinator_never_sleep() {
    // Lock-step waits go through the transport's wait; the real-time loops sleep only until an
    // absolute deadline (`realtime::clock::sleep_until`, which this needle does not match).
    let mut files = Vec::new();
    for d in ["agent", "coordinator"] {
        files.extend(rust_files(&repo().join("crates/formation-runtime/src").join(d)));
    }
    assert!(
        files.len() >= 4,
        "agent/ and coordinator/ hold their lock-step and real-time modules: {files:#?}"
    );
    for p in files {
        let text = read(&p);
        let sleeps = code_lines_with(&text, "sleep(");
        assert!(
            sleeps.is_empty(),
            "{}: waits must go through the transport's wait: {sleeps:#?}",
            p.display()
        );
    }
}

#[test]
fn fnv1a_is_written_once() {
    let defs: Vec<String> = rust_files(&repo().join("crates"))
        .into_iter()
        .filter(|f| {
            let t = read(f);
            t.contains("0x100000001b3") || t.contains("0x0000_0100_0000_01b3") || t.contains("1099511628211")
        })
        .map(|f| f.display().to_string())
        .collect();
    assert_eq!(defs.len(), 1, "the FNV prime appears in {defs:#?}");
    assert!(defs[0].ends_with("formation-scenario/src/lib.rs"), "{defs:#?}");
}

#[test]
fn no_crate_but_the_transports_knows_iceoryx2() {
    // The CLI (`--transport iceoryx2`, its help) and the report's prose name it; the runtime,
    // the scenario, the plots and the core are transport-agnostic.
    let allowed = [
        "crates/formation-ipc/",
        "crates/formation-bench/",
        "crates/formation/src/main.rs",
        "crates/formation/src/cli/transport.rs", // `--transport iceoryx2`, the one module naming transports
        "crates/formation/src/report/markdown.rs", // the report says what it measured over
    ];
    let mut found = Vec::new();
    for f in rust_files(&repo().join("crates")) {
        let shown = f.strip_prefix(repo()).unwrap().display().to_string();
        if allowed.iter().any(|a| shown.starts_with(a)) {
            continue;
        }
        if read(&f).to_lowercase().contains("iceoryx2") {
            found.push(shown);
        }
    }
    assert!(found.is_empty(), "iceoryx2 named in {found:#?}");
    // And the binary uses the transport only through formation-ipc.
    for f in rust_files(&repo().join("crates/formation/src")) {
        assert!(code_lines_with(&read(&f), "use iceoryx2").is_empty(), "{}", f.display());
    }
}

#[test]
fn exhaustiveness_is_never_silenced() {
    for f in rust_files(&repo().join("crates")) {
        let t = read(&f);
        assert!(
            !t.contains("allow(unreachable_patterns)"),
            "{} silences a match's exhaustiveness",
            f.display()
        );
    }
}

#[test]
fn the_ipc_readme_lists_the_crates_modules() {
    let lib = read(&repo().join("crates/formation-ipc/src/lib.rs"));
    let modules: Vec<&str> = lib
        .lines()
        .filter_map(|l| l.trim().strip_prefix("pub mod ").or_else(|| l.trim().strip_prefix("mod ")))
        .map(|m| m.trim_end_matches(';'))
        .collect();
    let readme = read(&repo().join("crates/formation-ipc/README.md"));
    let rows: Vec<&str> =
        readme.lines().filter(|l| l.starts_with("| `")).filter_map(|l| l.split('`').nth(1)).collect();
    let mut a = modules.clone();
    let mut b = rows.clone();
    a.sort_unstable();
    b.sort_unstable();
    assert_eq!(a, b, "formation-ipc/README.md's table against src/lib.rs's modules");
}

/// The crates of the workspace: (name, the formation-* crates it depends on), from the root
/// Cargo.toml's members and each member's [dependencies].
fn workspace_crates() -> Vec<(String, Vec<String>)> {
    let root = read(&repo().join("Cargo.toml"));
    let members = root.split("members = [").nth(1).and_then(|s| s.split(']').next()).unwrap_or_default();
    let mut out = Vec::new();
    for m in members.split(',').map(|m| m.trim().trim_matches('"')).filter(|m| !m.is_empty()) {
        let manifest = read(&repo().join(m).join("Cargo.toml"));
        let name = manifest
            .lines()
            .find_map(|l| l.strip_prefix("name = ").map(|v| v.trim_matches('"').to_string()))
            .unwrap_or_else(|| panic!("{m}/Cargo.toml has no name"));
        let deps =
            manifest.split("[dependencies]").nth(1).map(|d| d.split("\n[").next().unwrap_or(d)).unwrap_or("");
        let formation: Vec<String> = deps
            .lines()
            .filter_map(|l| l.split(['.', ' ', '=']).next())
            .filter(|d| d.starts_with("formation"))
            .map(str::to_string)
            .collect();
        out.push((name, formation));
    }
    out
}

/// ARCHITECTURE.md's crate table, in its order.
fn architecture_table() -> Vec<String> {
    let text = read(&repo().join("ARCHITECTURE.md"));
    let table = text.split("## Crates and what each owns").nth(1).expect("the crate table's section");
    table
        .lines()
        .skip_while(|l| !l.starts_with("| crate"))
        .skip(2)
        .take_while(|l| l.starts_with('|'))
        .filter_map(|l| l.split('`').nth(1).map(str::to_string))
        .collect()
}

#[test]
fn the_crate_table_is_the_workspace_and_dependencies_point_down_it() {
    let crates = workspace_crates();
    let table = architecture_table();
    let mut names: Vec<&String> = crates.iter().map(|(n, _)| n).collect();
    let mut rows: Vec<&String> = table.iter().collect();
    names.sort();
    rows.sort();
    assert_eq!(rows, names, "ARCHITECTURE.md's crate table against the workspace's members");
    let row = |n: &str| table.iter().position(|t| t == n).unwrap();
    for (name, deps) in &crates {
        for d in deps {
            assert!(
                row(d) > row(name),
                "{name} depends on {d}, which stands above it in ARCHITECTURE.md's table"
            );
        }
    }
}

#[test]
fn no_transport_stands_on_the_numerics_or_the_runtime() {
    let crates = workspace_crates();
    for t in ["formation-link", "formation-ipc", "formation-zenoh"] {
        let (_, deps) = crates.iter().find(|(n, _)| n == t).unwrap_or_else(|| panic!("{t} is a member"));
        for forbidden in [
            "formation-core",
            "formation-scenario",
            "formation-runtime",
            "formation-runfiles",
            "formation-sampled",
        ] {
            assert!(!deps.iter().any(|d| d == forbidden), "{t} depends on {forbidden}");
        }
    }
}
