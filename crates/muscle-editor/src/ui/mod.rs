//! The panels, one file each. Every `*_ui` function draws from the state it is given and
//! pushes [`Command`](crate::state::Command)s for what the user did; none of them changes the
//! muscle vector itself.

pub mod file_ui;
pub mod markers_ui;
pub mod menu_ui;
pub mod photo_ui;
pub mod reference_ui;
pub mod shortcuts;
pub mod sliders_ui;
pub mod status_ui;
pub mod timeline_ui;
pub mod view_ui;
