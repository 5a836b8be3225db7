//! How the library reports errors: one `thiserror` enum per area whose variants carry the data
//! at fault (file, line, key, topic, node) and the underlying error as their source —
//! [`crate::ros::NodeError`], [`crate::bag::reference::ReferenceError`],
//! [`crate::autoware::maps::MapsError`], and the crates' own (`ConfigError`, `CycleError`,
//! `BagError`, …). `anyhow` is used only at the binaries' edges (`src/main.rs`, `src/cli/`,
//! `src/bin/`), which print [`chain`]'s text.

use std::error::Error;

/// `error` and its sources, `a: b: c`: the whole message a user reads (as anyhow's `{:#}`
/// prints it). A source whose text its error already ends with is not repeated (ros2-client's
/// and RustDDS's errors print their source themselves).
pub fn chain(error: &dyn Error) -> String {
    let mut text = error.to_string();
    let mut next = error.source();
    while let Some(cause) = next {
        let cause_text = cause.to_string();
        if !text.ends_with(&cause_text) {
            text.push_str(": ");
            text.push_str(&cause_text);
        }
        next = cause.source();
    }
    text
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_chain_is_each_error_after_the_one_it_caused() {
        let err = crate::ros::NodeError::Summary {
            path: "out/summary.json".into(),
            source: std::io::Error::new(std::io::ErrorKind::NotFound, "no such directory"),
        };
        assert_eq!(
            chain(&err),
            "out/summary.json: cannot write the summary: no such directory"
        );
    }

    #[test]
    fn a_source_its_error_already_prints_is_not_repeated() {
        let dds = ros2_client::CreateError::Io(std::io::Error::other("port 7400 in use"));
        let err = crate::ros::NodeError::Spinner(dds);
        assert_eq!(
            chain(&err),
            "cannot create the spinner: create I/O error: port 7400 in use"
        );
    }
}
