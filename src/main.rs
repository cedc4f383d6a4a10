//! memscal: the command line (`memscal::cmd::args`) with the wizard handed in. The work lives in
//! the library.

use memscal::cmd::{args, Failure};

fn gui(start: args::GuiStart) -> Result<(), Failure> {
    memscal::gui::run(start.speed, start.autopilot, start.plan)
        .map_err(|e| Failure::error(format!("the window could not open: {e}")))
}

fn main() {
    std::process::exit(args::main(gui));
}
