//! End-to-end tests: run the `emt` binary over the fixtures in `netlists/`, `cases/` and `tests/`.
//! One module per subcommand or study; shared helpers in `util`.

mod behavioural;
mod case_init;
mod cases;
mod cli;
mod controlled;
mod dc_op;
mod design;
mod grid;
mod line_study;
mod lines;
mod meas;
mod netlist_if;
mod nonlinear;
mod ride_through;
mod robust;
mod saturable;
mod scan;
mod scan_dvr;
mod sim;
mod snapshot;
mod spice;
mod steady;
mod sweep;
mod sweep_netlist;
mod tank;
mod thd;
mod util;
mod xval;
