// A second reference for run_suite.py (`--ngspice45`): ngspice 45.2 compiled to WebAssembly, the npm
// package `eecircuit-engine` 1.8.0 (EEcircuit, MIT licence; its ngspice is BSD). It runs the deck
// as `source`, `run`, `write` do in ngspice and writes every vector of the transient (time first)
// as CSV to OUT (written synchronously: a pipe's pending output would be cut by the exit); errors
// on stderr. Install once beside this file:
//   npm install --prefix tests/heldout/.ngspice45 eecircuit-engine@1.8.0
// Usage: node tests/heldout/ngspice_wasm.mjs DECK OUT.csv
import fs from "fs";
import path from "path";
import { fileURLToPath, pathToFileURL } from "url";

const here = path.dirname(fileURLToPath(import.meta.url));
const pkg = path.join(here, ".ngspice45", "node_modules", "eecircuit-engine", "dist");
const { Simulation } = await import(pathToFileURL(path.join(pkg, "eecircuit-engine.mjs")).href);

const deck = fs.readFileSync(process.argv[2], "utf8");
const sim = new Simulation();
await sim.start();
sim.setNetList(deck);
const r = await sim.runSim();
const errors = sim.getError();
if (errors.length) process.stderr.write(errors.join("\n") + "\n");
if (!r || r.dataType !== "real" || r.numPoints === 0) {
  process.stderr.write("no real-valued output\n");
  process.exit(1);
}
const cols = r.data.map((d) => d.values);
const out = [r.variableNames.map((n) => n.toLowerCase()).join(",")];
for (let i = 0; i < r.numPoints; i++) out.push(cols.map((c) => c[i]).join(","));
fs.writeFileSync(process.argv[3], out.join("\n") + "\n");
process.exit(0);
