#!/usr/bin/env python3
"""Write the seed corpora of the fuzz targets into fuzz/corpus/<target>/seed-*.

Sources: netlists/ (all .cir), tests/bad-inputs/, the multi-line netlist string literals of
crates/netlist/src/tests/*.rs and tests/e2e/sim.rs, the structures of issue 25 (deep nesting, large counts), cases/*.toml, and waveform files written by
`emt sim` (pass the binary as the first argument; without it the CSV/COMTRADE seeds come only from
tests/bad-inputs/waveforms). Run from anywhere: `python3 fuzz/make_seeds.py [path/to/emt]`.
"""
import glob, hashlib, os, re, subprocess, sys, tempfile

root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
corpus = os.path.join(root, "fuzz", "corpus")


def put(target, data):
    if isinstance(data, str):
        data = data.encode()
    d = os.path.join(corpus, target)
    os.makedirs(d, exist_ok=True)
    with open(os.path.join(d, "seed-" + hashlib.sha1(data).hexdigest()[:16]), "wb") as f:
        f.write(data)


def literals(path):
    text = open(path, encoding="utf-8").read()
    for m in re.finditer(r'"((?:[^"\\]|\\.)*)"', text, re.S):
        s = m.group(1)
        if ("\n" in s or "\\n" in s) and len(s) > 20:
            s = re.sub(r"\\\n\s*", "", s)  # Rust line continuation
            try:
                s = s.encode().decode("unicode_escape")
            except UnicodeDecodeError:
                continue
            yield s


for p in glob.glob(os.path.join(root, "netlists", "**", "*.cir"), recursive=True):
    put("netlist", open(p, "rb").read())
for p in glob.glob(os.path.join(root, "tests", "bad-inputs", "netlists", "*")):
    put("netlist", open(p, "rb").read())
for p in ([os.path.join(root, "crates/netlist/src/tests.rs"), os.path.join(root, "tests/e2e/sim.rs")]
          + sorted(glob.glob(os.path.join(root, "crates", "netlist", "src", "tests", "*.rs")))):
    if os.path.exists(p):
        for s in literals(p):
            put("netlist", s)
put("netlist", "params, subcircuits, includes\n.include lib.cir\n.param a=2 b={a*3+sqrt(4)} c={max(a,b)/min(a,b)}\n"
    ".subckt cell in out r=1 c=1u\nR1 in m {r}\nC1 m 0 {c}\nX1 m out rl r={r*2}\n.ends\n"
    "V1 s 0 SIN(0 {b} 50 0 0 30)\nX1 s o cell r={a}\nX2 o 0 cell c={1u*a}\n.tran 1u 100u\n.probe v(o) i(v1)\n.end\n")
# the structures of issue 25 (crates/netlist/src/limits.rs), just past each limit and small: deep
# nesting (parentheses, calls, unary minus, .if, .subckt, instances, parameter chains) and large counts
# (a hierarchy of 10^10 elements, 2^70 by doubling, 10 001 probes)
tail = "V1 a 0 1\nR1 a 0 1k\n.tran 1u 10u uic\n.end\n"
put("netlist", "deep parens\n.param p={" + "(" * 101 + "1" + ")" * 101 + "}\n" + tail)
put("netlist", "deep calls\n.param p={" + "max(1," * 101 + "1" + ")" * 101 + "}\n" + tail)
put("netlist", "deep minus\nR2 a 0 {" + "-" * 101 + "1}\n" + tail)
put("netlist", "long sum\nR2 a 0 {" + "+".join(["1"] * 1001) + "}\n" + tail)
put("netlist", "deep if\n.param a=1\n" + ".if (a == 1)\n" * 101 + "R2 a 0 1k\n" + ".endif\n" * 101 + tail)
put("netlist", "deep subckt\n" + "".join(f".subckt s{k} p\n" for k in range(101)) + "R9 p 0 1\n"
    + "".join(f".ends s{k}\n" for k in reversed(range(101))) + tail)
put("netlist", "deep instances\n" + "".join(f".subckt s{k} p\nX1 p s{k + 1}\n.ends\n" for k in range(101))
    + ".subckt s101 p\nR1 p 0 1\n.ends\nX1 a s0\n" + tail)
put("netlist", "param chain\n" + "".join(f".param p{k}={{p{k + 1}+1}}\n" for k in range(201))
    + ".param p201=1\nR2 a 0 {p0}\n" + tail)
put("netlist", "10^10 elements\n.subckt l0 p\n" + "".join(f"R{k} p 0 1\n" for k in range(10)) + ".ends\n"
    + "".join(f".subckt l{v} p\n" + "".join(f"X{k} p l{v - 1}\n" for k in range(10)) + ".ends\n" for v in range(1, 10))
    + "X1 a l9\n" + tail)
put("netlist", "2^70 elements\n.subckt b0 p\nR1 p 0 1\nR2 p 0 1\n.ends\n"
    + "".join(f".subckt b{v} p\nX1 p b{v - 1}\nX2 p b{v - 1}\n.ends\n" for v in range(1, 70)) + "X1 a b69\n" + tail)
put("netlist", "many probes\n" + "".join(".save" + " v(a)" * 1000 + "\n" for _ in range(11)) + tail)
put("netlist", "silent substitutions\n.param pi=3\n.model dd D(Rs=-1 n=0)\n.subckt s a\nR1 a mid 1\nR2 mid 0 1\n.ends\n"
    "X1 a s\nRx1.r1 a 0 1\nR3 x1.mid 0 1\nL1 a 0 1m\nL2 b 0 1m\nK1 L1 L2 0.5\nK2 L2 L1 0.5\nD1 a b dd\n" + tail)
for p in glob.glob(os.path.join(root, "cases", "*.toml")) + glob.glob(os.path.join(root, "tests", "bad-inputs", "cases", "*")):
    put("case_file", open(p, "rb").read())
put("case_file", b"#set scenario.level_cm=17\n" + open(os.path.join(root, "cases", "tank.toml"), "rb").read())
for p in glob.glob(os.path.join(root, "tests", "bad-inputs", "waveforms", "*.csv")):
    put("csv_reader", open(p, "rb").read())
for p in glob.glob(os.path.join(root, "tests", "bad-inputs", "waveforms", "*.cfg")):
    dat = p[:-4] + ".dat"
    put("comtrade_reader", open(p, "rb").read() + (b"\0\0" + open(dat, "rb").read() if os.path.exists(dat) else b""))
if len(sys.argv) > 1:
    emt = sys.argv[1]
    with tempfile.TemporaryDirectory() as d:
        net = os.path.join(d, "n.cir")
        open(net, "w").write("seed\nV1 a 0 SIN(0 1 50)\nR1 a b 1\nL1 b 0 1m\nC1 b 0 10u\n.tran 100u 40m\n.probe v(b) i(l1)\n.end\n")
        subprocess.run([emt, "sim", net, "-o", os.path.join(d, "o.csv")], check=True, capture_output=True)
        put("csv_reader", open(os.path.join(d, "o.csv"), "rb").read())
        subprocess.run([emt, "sim", net, "-o", os.path.join(d, "o.cfg")], check=True, capture_output=True)
        put("comtrade_reader", open(os.path.join(d, "o.cfg"), "rb").read() + b"\0\0" + open(os.path.join(d, "o.dat"), "rb").read())
for t in sorted(os.listdir(corpus)):
    print(t, len(os.listdir(os.path.join(corpus, t))), "seeds")
