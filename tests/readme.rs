//! README.md's example outputs are what the program prints: every fenced block whose first line
//! is a `$ ` command is run (in a scratch directory with the repository's `params/`, `cycles/`,
//! `bags/` and `examples/`, `ev_plant` on the PATH) and its output compared with the lines under it.
//! `EV_PLANT_UPDATE_README=1` rewrites the blocks with what the program prints now — after an
//! intended change of numbers (a new default vehicle, say); then read the diff.
//!
//! The wall-time row is the one line not compared: it is one run on one machine, and the README
//! says so.

use std::path::{Path, PathBuf};
use std::process::Command;

const README: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/README.md");

/// Commands this test runs: the offline program and the shell's `printf`. The FMU's block
/// needs the `ev_fmu` library built and FMPy installed, so it is not run here.
const CHECKED_COMMANDS: [&str; 8] = [
    "ev_plant simulate",
    "ev_plant sweep",
    "ev_plant calibrate",
    "ev_plant label",
    "ev_plant perf",
    "ev_plant cycles",
    "cargo run --release",
    "printf ",
];

/// The varying row, kept as the README has it.
const WALL_TIME_ROW: &str = "simulated / wall time";

/// The varying rows: `simulate`'s wall-time row and the sweep's `N points in S s on T threads`.
fn is_wall_time_row(line: &str) -> bool {
    line.starts_with(WALL_TIME_ROW) || (line.contains(" points in ") && line.contains(" s on "))
}

/// One `$ command` of a block and the output lines the README shows under it.
struct Example {
    command: String,
    expected: Vec<String>,
}

/// A fenced block of examples: the README line of its first command and its examples.
struct Block {
    first_line: usize,
    examples: Vec<Example>,
}

fn blocks(readme: &str) -> Vec<Block> {
    let lines: Vec<&str> = readme.lines().collect();
    let mut blocks = Vec::new();
    let mut i = 0;
    while i < lines.len() {
        let opens = lines[i].starts_with("```");
        if opens && lines.get(i + 1).is_some_and(|l| l.starts_with("$ ")) {
            let mut block = Block {
                first_line: i + 2,
                examples: Vec::new(),
            };
            i += 1;
            while !lines[i].starts_with("```") {
                if let Some(command) = lines[i].strip_prefix("$ ") {
                    block.examples.push(Example {
                        command: command.to_string(),
                        expected: Vec::new(),
                    });
                } else {
                    let example = block.examples.last_mut().expect("a command first");
                    example.expected.push(lines[i].to_string());
                }
                i += 1;
            }
            let checked = block
                .examples
                .iter()
                .all(|e| CHECKED_COMMANDS.iter().any(|c| e.command.starts_with(c)));
            if checked {
                blocks.push(block);
            }
        } else if opens {
            // Skip a block of other text (shell without outputs, YAML, …).
            i += 1;
            while !lines[i].starts_with("```") {
                i += 1;
            }
        }
        i += 1;
    }
    blocks
}

/// A scratch directory that looks like the repository to a command.
fn scratch() -> tempfile::TempDir {
    let dir = tempfile::tempdir().unwrap();
    for name in ["params", "cycles", "bags", "examples"] {
        std::os::unix::fs::symlink(
            Path::new(env!("CARGO_MANIFEST_DIR")).join(name),
            dir.path().join(name),
        )
        .unwrap();
    }
    dir
}

fn run(command: &str, dir: &Path) -> Vec<String> {
    let bin_dir = PathBuf::from(env!("CARGO_BIN_EXE_ev_plant"))
        .parent()
        .unwrap()
        .to_path_buf();
    let path = format!(
        "{}:{}",
        bin_dir.display(),
        std::env::var("PATH").unwrap_or_default()
    );
    // The main job's `cargo run --release` is the binary this test was built with.
    let command = command.replace("cargo run --release", "ev_plant");
    let o = Command::new("sh")
        .args(["-c", &command])
        .current_dir(dir)
        .env("PATH", path)
        .output()
        .unwrap();
    assert!(
        o.status.success(),
        "README command `{command}` failed ({:?}):\n{}",
        o.status,
        String::from_utf8_lossy(&o.stderr)
    );
    String::from_utf8(o.stdout)
        .unwrap()
        .lines()
        .map(str::to_string)
        .collect()
}

/// `printed`, with the README's own wall-time row in place of the one printed now.
fn with_readme_wall_time(printed: Vec<String>, expected: &[String]) -> Vec<String> {
    let readme_row = expected.iter().find(|l| is_wall_time_row(l));
    printed
        .into_iter()
        .map(|line| match readme_row {
            Some(row) if is_wall_time_row(&line) => row.clone(),
            _ => line,
        })
        .collect()
}

#[test]
fn every_readme_example_output_is_what_the_program_prints() {
    let readme = std::fs::read_to_string(README).unwrap();
    let blocks = blocks(&readme);
    assert!(blocks.len() >= 4, "{} example blocks", blocks.len());
    let update = std::env::var_os("EV_PLANT_UPDATE_README").is_some();
    let mut mismatches = Vec::new();
    let mut replacements: Vec<(String, String)> = Vec::new();
    for block in &blocks {
        let dir = scratch();
        let mut old = String::new();
        let mut new = String::new();
        for example in &block.examples {
            let printed =
                with_readme_wall_time(run(&example.command, dir.path()), &example.expected);
            for text in [&mut old, &mut new] {
                text.push_str(&format!("$ {}\n", example.command));
            }
            for line in &example.expected {
                old.push_str(line);
                old.push('\n');
            }
            for line in &printed {
                new.push_str(line);
                new.push('\n');
            }
            if printed != example.expected {
                mismatches.push(format!(
                    "README.md line {}: `{}` prints\n{}\nwhere the README shows\n{}",
                    block.first_line,
                    example.command,
                    printed.join("\n"),
                    example.expected.join("\n")
                ));
            }
        }
        replacements.push((old, new));
    }
    if update {
        let mut text = readme.clone();
        for (old, new) in &replacements {
            text = text.replacen(old.as_str(), new, 1);
        }
        if text != readme {
            std::fs::write(README, text).unwrap();
        }
        return;
    }
    assert!(
        mismatches.is_empty(),
        "{}\n(EV_PLANT_UPDATE_README=1 cargo test --release --test readme rewrites them)",
        mismatches.join("\n\n")
    );
}
