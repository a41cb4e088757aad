#!/usr/bin/env python3
"""Write the netlists of the bad-input catalogue that probe the netlist reader's limits (issue 25):
deep nesting and large counts. Each file stays under 200 KB; the issue's full-size inputs (10^5
terms, 10^4 chained parameters, 10^6 PWL points, chained includes) are generated in the netlist
crate's unit tests instead. Run from anywhere: python3 tests/bad-inputs/netlists/make_limits.py"""
import os

HERE = os.path.dirname(os.path.abspath(__file__))
TAIL = "V1 a 0 1\nR1 a 0 1k\n.tran 1u 10u uic\n.end\n"


def write(name, text):
    with open(os.path.join(HERE, name), "w") as f:
        f.write(text)


def main():
    n = 3000
    write("limit_deep_parens.cir",
          "deep parentheses\n.param p={" + "(" * n + "1" + ")" * n + "}\n" + TAIL)
    write("limit_deep_calls.cir",
          "deep function calls\n.param p={" + "abs(" * n + "1" + ")" * n + "}\n" + TAIL)
    write("limit_long_sum.cir",
          "a long sum\n.param p={" + "+".join(["1"] * 20000) + "}\n" + TAIL)
    write("limit_deep_if.cir",
          "deep .if\n.param a=1\n" + ".if (a == 1)\n" * n + "R2 a 0 1k\n" + ".endif\n" * n + TAIL)
    write("limit_deep_subckt_defs.cir",
          "deep .subckt definitions\n"
          + "".join(f".subckt s{k} p\n" for k in range(n))
          + "R9 p 0 1k\n"
          + "".join(f".ends s{k}\n" for k in reversed(range(n)))
          + TAIL)
    m = 2000
    write("limit_deep_instances.cir",
          "deep instance hierarchy\n"
          + "".join(f".subckt s{k} p\nX1 p s{k + 1}\n.ends\n" for k in range(m))
          + f".subckt s{m} p\nR1 p 0 1k\n.ends\nX1 a s0\n" + TAIL)
    write("limit_param_chain.cir",
          "chained parameters\n"
          + "".join(f".param p{k}={{p{k + 1}+1}}\n" for k in range(n))
          + f".param p{n}=1\n" + TAIL)
    # 10 levels of 10 instances each (plus 10 resistors at the bottom): 10^10 elements
    levels = 10
    text = "2e9 elements\n.subckt l0 p\n" + "".join(f"R{k} p 0 1k\n" for k in range(10)) + ".ends\n"
    for lv in range(1, levels):
        text += f".subckt l{lv} p\n" + "".join(f"X{k} p l{lv - 1}\n" for k in range(10)) + ".ends\n"
    text += f"X1 a l{levels - 1}\n" + TAIL
    write("limit_huge_hierarchy.cir", text)
    write("limit_many_probes.cir",
          "too many probes\n" + "".join(".save" + " v(a)" * 1000 + "\n" for _ in range(11)) + TAIL)


if __name__ == "__main__":
    main()
