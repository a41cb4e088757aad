//! Behaviour shared by every subcommand: a closed standard output (`emt ... | head`) ends quietly.

use crate::util::emt;
use std::io::{BufRead, BufReader};
use std::process::Stdio;

#[test]
fn closed_stdout_is_a_quiet_end_not_a_panic() {
    let mut c = emt();
    c.args(["run", "cases/tank.toml", "-o"])
        .arg(crate::util::scratch("cli-pipe"));
    let mut child = c
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let mut out = BufReader::new(child.stdout.take().unwrap());
    let mut first = String::new();
    out.read_line(&mut first).unwrap();
    assert!(first.contains("Table 4.1"), "{first}");
    drop(out); // the reader goes away, as `head -1` does
    let result = child.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&result.stderr);
    assert!(!err.contains("panicked"), "{err}");
    assert_eq!(result.status.code(), Some(0), "{err}");
}
