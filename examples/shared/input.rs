//! Input and app-state logic that needs no window, shared by the desktop demo and the
//! Android app and tested on the host: touch gestures, on-screen buttons, gravity from an
//! accelerometer, the suspend/resume state and the particle budget.

use sph2d::glam::Vec2;

use super::scene::Action;

/// What the fingers on the screen ask for.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Gesture {
    /// No finger down.
    None,
    /// One finger: pour at its position (pixels).
    Pour(Vec2),
    /// Two or more fingers: push away from their centroid (pixels).
    Push(Vec2),
}

/// The fingers currently down, by touch id.
#[derive(Debug, Clone, Default)]
pub struct Touches {
    down: Vec<(u64, Vec2)>,
    /// Fingers that landed on a button: ignored until they lift.
    ignored: Vec<u64>,
}

/// A touch event's phase, independent of the windowing crate.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Phase {
    /// A finger went down.
    Started,
    /// A finger moved.
    Moved,
    /// A finger went up.
    Ended,
    /// The system took the touch away.
    Cancelled,
}

impl Touches {
    /// Ignores finger `id` until it lifts (it pressed a button).
    pub fn ignore(&mut self, id: u64) {
        if !self.ignored.contains(&id) {
            self.ignored.push(id);
        }
    }

    /// Records one touch event at `at` (pixels).
    pub fn update(&mut self, id: u64, phase: Phase, at: Vec2) {
        if let Some(k) = self.ignored.iter().position(|&i| i == id) {
            if matches!(phase, Phase::Ended | Phase::Cancelled) {
                self.ignored.remove(k);
            }
            return;
        }
        let known = self.down.iter().position(|(i, _)| *i == id);
        match (phase, known) {
            (Phase::Started | Phase::Moved, Some(k)) => self.down[k].1 = at,
            (Phase::Started | Phase::Moved, None) => self.down.push((id, at)),
            (Phase::Ended | Phase::Cancelled, Some(k)) => {
                self.down.remove(k);
            }
            (Phase::Ended | Phase::Cancelled, None) => {}
        }
    }

    /// Lifts every finger (the app lost focus or was suspended).
    pub fn clear(&mut self) {
        self.down.clear();
        self.ignored.clear();
    }

    /// One finger pours, two or more push at their centroid.
    pub fn gesture(&self) -> Gesture {
        match self.down.len() {
            0 => Gesture::None,
            1 => Gesture::Pour(self.down[0].1),
            n => Gesture::Push(self.down.iter().map(|(_, p)| *p).sum::<Vec2>() / n as f32),
        }
    }
}

/// An on-screen button: a rectangle in pixels (top-left origin) and its action.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Button {
    /// Top-left corner, pixels.
    pub min: Vec2,
    /// Bottom-right corner, pixels.
    pub max: Vec2,
    /// The label drawn on it.
    pub label: &'static str,
    /// What a tap does.
    pub action: ButtonAction,
}

/// What a button does.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ButtonAction {
    /// Reset the scene.
    Reset,
    /// Switch the accelerometer tilt on or off.
    ToggleTilt,
    /// Next scene preset.
    NextScene,
}

impl ButtonAction {
    /// The scene action, if the button maps to one (tilt is app state).
    pub fn scene_action(self) -> Option<Action> {
        match self {
            ButtonAction::Reset => Some(Action::Reset),
            ButtonAction::NextScene => Some(Action::NextScene),
            ButtonAction::ToggleTilt => None,
        }
    }
}

/// The touch buttons along the top-right edge of a `size`-pixel screen, `scale` pixels per
/// glyph cell: RESET, TILT and SCENE, as the thesis' app had a RESET button.
pub fn buttons(size: Vec2, scale: f32) -> [Button; 3] {
    let (w, h) = (40.0 * scale, 14.0 * scale);
    let gap = 4.0 * scale;
    let top = 40.0 * scale;
    let make = |k: usize, label, action| {
        let min = Vec2::new(size.x - (k as f32 + 1.0) * (w + gap), top);
        Button {
            min,
            max: min + Vec2::new(w, h),
            label,
            action,
        }
    };
    [
        make(0, "RESET", ButtonAction::Reset),
        make(1, "TILT", ButtonAction::ToggleTilt),
        make(2, "SCENE", ButtonAction::NextScene),
    ]
}

/// The button under `at` (pixels), if any.
pub fn hit(buttons: &[Button], at: Vec2) -> Option<ButtonAction> {
    buttons
        .iter()
        .find(|b| at.cmpge(b.min).all() && at.cmple(b.max).all())
        .map(|b| b.action)
}

/// Gravity direction on the screen (world axes: x right, y up) from an accelerometer
/// reading in Android's device axes (x right, y up along the screen in portrait, z out of
/// it; at rest the sensor reads +9.81 m/s² *up*, the reaction to gravity), for a display
/// rotated by `quarter_turns` × 90° counter-clockwise from portrait. As the thesis' app
/// did: take the vector in the screen plane, normalise it, and let the scene scale it to
/// 9.81 m/s². `None` when the phone lies flat (nothing in the screen plane) or the reading
/// is not finite.
pub fn gravity_from_accelerometer(reading: [f32; 3], quarter_turns: u32) -> Option<Vec2> {
    let screen = Vec2::new(-reading[0], -reading[1]);
    if !screen.is_finite() || screen.length() < 1.0 {
        return None;
    }
    let rotated = match quarter_turns % 4 {
        0 => screen,
        1 => Vec2::new(-screen.y, screen.x),
        2 => -screen,
        _ => Vec2::new(screen.y, -screen.x),
    };
    Some(rotated.normalize())
}

/// Whether the app is running or suspended (Android destroys the surface on suspend and
/// makes a new one on resume). The scene lives in the app, not in the surface, so it
/// survives both; it is not stepped while suspended, and the first frame after a resume
/// steps by one nominal frame instead of the whole time away.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Lifecycle {
    suspended: bool,
    resumed_now: bool,
}

impl Lifecycle {
    /// The app was suspended: stop stepping.
    pub fn suspend(&mut self) {
        self.suspended = true;
    }

    /// The app was resumed (a new surface comes with it).
    pub fn resume(&mut self) {
        if self.suspended {
            self.resumed_now = true;
        }
        self.suspended = false;
    }

    /// Whether a frame should run.
    pub fn running(&self) -> bool {
        !self.suspended
    }

    /// The time to simulate this frame given the wall-clock time since the last one:
    /// `nominal` right after a resume (the gap is time away, not simulation time).
    pub fn frame_dt(&mut self, since_last: f32, nominal: f32) -> f32 {
        if std::mem::take(&mut self.resumed_now) {
            nominal
        } else {
            since_last
        }
    }
}

/// The particle budget: the most particles pouring may create, adapted to the measured
/// step time so the frame holds its rate on the device at hand.
///
/// Policy: the step may use half the frame (8.3 ms at 60 fps), leaving the rest to
/// rendering and the system. From the smoothed step time per particle it sets the budget
/// to what fits that half; it never goes below the initial scene (pouring just stops) and
/// moves by at most 10% a second, so a hiccup does not throw liquid away.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Budget {
    /// Share of the frame time the step may use.
    pub share: f32,
    /// Target frame time. Unit: s.
    pub frame: f32,
    /// Smoothed step cost per particle. Unit: s.
    per_particle: f32,
}

impl Budget {
    /// A budget for `fps` frames per second, the step using `share` of each frame.
    pub fn new(fps: f32, share: f32) -> Self {
        Self {
            share,
            frame: 1.0 / fps,
            per_particle: 0.0,
        }
    }

    /// Feeds one frame's step time for `particles` particles and returns the new particle
    /// budget, starting from `current` and never below `floor`.
    pub fn update(
        &mut self,
        step_time: f32,
        particles: usize,
        current: usize,
        floor: usize,
    ) -> usize {
        if particles == 0 || !(step_time.is_finite() && step_time > 0.0) {
            return current.max(floor);
        }
        let sample = step_time / particles as f32;
        self.per_particle = if self.per_particle == 0.0 {
            sample
        } else {
            self.per_particle + 0.05 * (sample - self.per_particle)
        };
        let fits = (self.share * self.frame / self.per_particle) as usize;
        // At most 10% per second at 60 fps: 0.16% per frame.
        let step = (current as f32 * 0.0016).ceil() as usize;
        let next = if fits > current {
            current + step.min(fits - current)
        } else {
            current - step.min(current - fits)
        };
        next.max(floor)
    }
}
