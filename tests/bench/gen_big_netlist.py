#!/usr/bin/env python3
"""Generate a netlist of N elements for the parse+build memory/time measurement (docs/robustness.md).

`flat`: an R-C ladder, N/2 sections of a series resistor and a shunt capacitor, fed by a 50 Hz source.
`hier`: the same ladder built from nested subcircuits (10 sections per cell, cells of 10 cells, ...),
which exercises the elaboration of instances. Usage: gen_big_netlist.py N flat|hier > big.cir
"""
import sys

n = int(sys.argv[1])
kind = sys.argv[2] if len(sys.argv) > 2 else "flat"
sections = n // 2
out = [f"generated R-C ladder, {sections} sections ({2 * sections} elements + source), {kind}"]
out.append("V1 n0 0 SIN(0 1k 50)")
if kind == "flat":
    for k in range(sections):
        out.append(f"R{k} n{k} n{k + 1} 0.01")
        out.append(f"C{k} n{k + 1} 0 1u")
else:
    # cell0: one section; cellK: 10 cellK-1 in series
    out.append(".subckt cell0 a b\nR1 a b 0.01\nC1 b 0 1u\n.ends")
    level, size = 0, 1
    while size * 10 <= sections:
        level += 1
        size *= 10
        lines = [f".subckt cell{level} a b"]
        for j in range(10):
            na = "a" if j == 0 else f"m{j}"
            nb = "b" if j == 9 else f"m{j + 1}"
            lines.append(f"X{j} {na} {nb} cell{level - 1}")
        lines.append(".ends")
        out.append("\n".join(lines))
    count, node = 0, 0
    while count < sections:
        out.append(f"X{node} n{node} n{node + 1} cell{level}")
        node += 1
        count += size
out.append(".tran 1u 1u")
out.append(".probe v(n1)")
out.append(".end")
print("\n".join(out))
