//! Integration tests of bnb-pose: branch and bound equals exhaustive search
//! on toy objectives with sound bounds, over many seeds and thread counts;
//! unsound bounds are caught; budgets, targets and restrictions behave.
#![allow(clippy::unwrap_used)]

mod search;
mod toys;
