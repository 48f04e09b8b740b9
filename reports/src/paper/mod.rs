//! The paper's figures 2–7, regenerated from the built-in scenarios, each
//! beside the values the paper printed: one file per figure, and the parts
//! two figures share (`portrait.rs`, `sticks.rs`).

mod fig2;
mod fig3;
mod fig4;
mod fig5;
mod fig6;
mod fig7;
mod portrait;
mod sticks;

pub(crate) use fig2::fig2;
pub(crate) use fig3::fig3;
pub(crate) use fig4::fig4;
pub(crate) use fig5::fig5;
pub(crate) use fig6::fig6;
pub(crate) use fig7::fig7;
pub(crate) use sticks::stick;

use portrait::*;
use sticks::*;
