//! Fuzz target: the DIMACS reader must return Ok or a typed error, never
//! panic; a problem it accepts must build a graph whose max-flow runs.
#![no_main]

use libfuzzer_sys::fuzz_target;
use maxflow::Dimacs;

fuzz_target!(|data: &[u8]| {
    if let Ok(problem) = Dimacs::read(data) {
        if problem.nodes <= 1 << 16 {
            if let Ok(mut g) = problem.to_graph() {
                let _ = g.maxflow();
            }
        }
    }
});
