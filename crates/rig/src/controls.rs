//! [`LiveControls`]: changes a running session takes from another thread (a console) between
//! samples.

use std::sync::Mutex;

use sightline_camera::{StereoRig, TriangulateOptions};
use sightline_track::{Localizer, SearchWindow};
use sightline_vision::{ColorSpec, SelectPolicy};

use crate::error::RigError;
use crate::guard::lock;

/// The session's localiser setup besides the range: rig, selection, smallest blob, search
/// window, triangulation options.
type Setup = (
    StereoRig,
    SelectPolicy,
    u32,
    Option<SearchWindow>,
    TriangulateOptions,
);

/// Settings another thread hands to a running [`crate::LiveSession`]; each is taken at the
/// start of the next sample (never in the middle of one). Halting needs no control: set the
/// session's stop flag (what Ctrl-C does), and the head halts.
///
/// A new colour range is turned into a ready localiser **on the caller's thread** (building
/// one fills a colour lookup table, hundreds of milliseconds on a loaded machine: never on the
/// control thread); the session swaps it in, O(1).
///
/// ```
/// use sightline_rig::LiveControls;
/// use sightline_vision::ColorSpec;
/// let c = LiveControls::new();
/// c.set_range(ColorSpec::parse(&["0,120,60:20,255,255"], false).unwrap()).unwrap();
/// assert!(c.has_pending());
/// ```
#[derive(Default)]
pub struct LiveControls {
    /// What a localiser is built from besides the range (known once the session runs).
    setup: Mutex<Option<Setup>>,
    /// A range handed over before the session knew its setup.
    range: Mutex<Option<ColorSpec>>,
    /// The localiser for the newest range, ready to swap in.
    ready: Mutex<Option<(Localizer, ColorSpec)>>,
}

impl std::fmt::Debug for LiveControls {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("LiveControls")
            .field("pending", &self.has_pending())
            .finish_non_exhaustive()
    }
}

impl LiveControls {
    /// No pending change.
    pub fn new() -> LiveControls {
        LiveControls::default()
    }

    /// Segment with `range` from the next sample on (a later call before then replaces it).
    /// Refused when the range is invalid (nothing changes).
    pub fn set_range(&self, range: ColorSpec) -> Result<(), RigError> {
        let setup = *lock(&self.setup);
        match setup {
            Some((rig, select, min_area, window, options)) => {
                let mut loc =
                    Localizer::new(rig, range.clone(), select, min_area)?.with_window(window);
                loc.options = options;
                *lock(&self.ready) = Some((loc, range));
            }
            None => {
                range
                    .validate()
                    .map_err(|source| sightline_track::TrackError::Vision {
                        what: "colour range".into(),
                        source,
                    })?;
                *lock(&self.range) = Some(range);
            }
        }
        Ok(())
    }

    /// Whether a change waits for the session.
    pub fn has_pending(&self) -> bool {
        lock(&self.range).is_some() || lock(&self.ready).is_some()
    }

    /// The session's setup (before its loop starts): a range handed over earlier is built now.
    pub(crate) fn configure(
        &self,
        rig: StereoRig,
        select: SelectPolicy,
        min_area: u32,
        window: Option<SearchWindow>,
    ) -> Result<(), RigError> {
        self.configure_with(rig, select, min_area, window, TriangulateOptions::default())
    }

    /// [`LiveControls::configure`] with the localiser's triangulation options.
    pub(crate) fn configure_with(
        &self,
        rig: StereoRig,
        select: SelectPolicy,
        min_area: u32,
        window: Option<SearchWindow>,
        options: TriangulateOptions,
    ) -> Result<(), RigError> {
        *lock(&self.setup) = Some((rig, select, min_area, window, options));
        let early = lock(&self.range).take();
        match early {
            Some(range) => self.set_range(range),
            None => Ok(()),
        }
    }

    /// The ready localiser and its range, if a change waits (taken).
    pub(crate) fn take(&self) -> Option<(Localizer, ColorSpec)> {
        lock(&self.ready).take()
    }
}
