//! The operator TUI (ratatui + crossterm), in the Elm architecture: a [`model::Model`], one
//! [`msg::Msg`] enum, [`update::update`] returning [`update::Command`]s, and
//! [`view::view`] drawing the Model. The [`runtime`] merges the terminal's events, a tick and
//! the background work into one channel and carries out the commands. Only this module imports
//! ratatui or crossterm.

pub mod keys;
pub mod model;
pub mod msg;
pub mod perception;
pub mod runtime;
pub mod scenes;
pub mod see;
pub mod topdown;
pub mod update;
pub mod view;
