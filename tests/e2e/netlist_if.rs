//! `.if`/`.elseif`/`.else`/`.endif` blocks (top level and inside subcircuits, driven by `.param`s and
//! instance parameters) choose the same branches in emt and in ngspice 39 (`ngspice -b`).

use crate::util::{emt, require_tool, run, scratch};
use std::process::Command;

fn netlist(kind: u32) -> String {
    format!(
        "if blocks\n.param kind={kind} r2=5\n.subckt ld a params: k=0\n.if (k == 1)\nR1 a 0 1k\n\
         .elseif (k == 2)\nR1 a 0 2k\n.else\nR1 a 0 3k\n.endif\n.ends ld\nV1 in 0 DC 1\n\
         .if (kind == 1 && r2 > 2)\nR9 in mid 1k\n.else\nR9 in mid 9k\n.endif\n\
         X1 mid ld params: k={{kind+1}}\nX2 mid ld\n.if (kind != 1)\nR8 in 0 1\n.endif\n\
         .tran 1u 5u 0 1u uic\n.probe v(mid)\n.control\nrun\nprint v(mid)\n.endc\n.end\n"
    )
}

/// The last printed value of `print v(mid)` in ngspice's output.
fn ngspice_mid(path: &std::path::Path) -> f64 {
    let o = Command::new("ngspice")
        .arg("-b")
        .arg(path)
        .output()
        .expect("run ngspice");
    let text = String::from_utf8_lossy(&o.stdout);
    text.lines()
        .rev()
        .find_map(|l| {
            let f: Vec<&str> = l.split_whitespace().collect();
            (f.len() == 3 && f[0].parse::<u32>().is_ok())
                .then(|| f[2].parse::<f64>().ok())
                .flatten()
        })
        .unwrap_or_else(|| panic!("no `print v(mid)` rows from ngspice:\n{text}"))
}

fn emt_mid(path: &std::path::Path) -> f64 {
    let o = run({
        let mut c = emt();
        c.arg("sim").arg(path).args(["-o", "-"]);
        c
    });
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let text = String::from_utf8_lossy(&o.stdout);
    let last = text.lines().last().unwrap();
    last.split(',').nth(1).unwrap().parse().unwrap()
}

#[test]
fn if_blocks_choose_the_same_branches_as_ngspice() {
    require_tool(
        "ngspice",
        "install ngspice 39 (Debian/Ubuntu: `apt-get install ngspice`)",
    );
    let dir = scratch("netlist_if");
    // kind = 1: R9 = 1k, X1.R1 = 2k, X2.R1 = 3k: v(mid) = 1.2k / 2.2k;
    // kind = 2: R9 = 9k, X1.R1 = X2.R1 = 3k: v(mid) = 1.5k / 10.5k
    for (kind, expect) in [(1, 1.2 / 2.2), (2, 1.5 / 10.5)] {
        let p = dir.join(format!("if{kind}.cir"));
        std::fs::write(&p, netlist(kind)).unwrap();
        let (ng, ours) = (ngspice_mid(&p), emt_mid(&p));
        assert!(
            (ng - expect).abs() < 1e-6,
            "kind {kind}: ngspice {ng}, expected {expect}"
        );
        assert!(
            (ours - expect).abs() < 1e-9,
            "kind {kind}: emt {ours}, expected {expect}"
        );
    }
}
