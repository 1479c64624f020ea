//! The rolling observation window: a fixed-capacity ring of the last `window` frames.

use nalgebra::{Point3, Vector3};

/// One frame as the window keeps it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Sample {
    /// Frame number (1 for the first observed frame).
    pub frame: u64,
    /// End-effector position.
    pub ee: Point3<f64>,
    /// Gripper width.
    pub q: f64,
    /// The current target's position, if there is a target and it was seen this frame.
    pub target: Option<Point3<f64>>,
}

/// Ring buffer of the last `capacity` samples; allocated once, never grows.
#[derive(Debug, Clone)]
pub(crate) struct Window {
    buf: Vec<Sample>,
    capacity: usize,
    head: usize,
}

impl Window {
    pub(crate) fn new(capacity: usize) -> Self {
        Self {
            buf: Vec::with_capacity(capacity),
            capacity,
            head: 0,
        }
    }

    pub(crate) fn clear(&mut self) {
        self.buf.clear();
        self.head = 0;
    }

    pub(crate) fn push(&mut self, s: Sample) {
        if self.buf.len() < self.capacity {
            self.buf.push(s);
        } else {
            self.buf[self.head] = s;
            self.head = (self.head + 1) % self.capacity;
        }
    }

    /// Oldest to newest.
    pub(crate) fn iter(&self) -> impl Iterator<Item = &Sample> + '_ {
        let (newer, older) = self.buf.split_at(self.head);
        older.iter().chain(newer.iter())
    }

    pub(crate) fn is_full(&self) -> bool {
        self.buf.len() == self.capacity
    }

    /// The newest sample, mutable (to attach a target chosen after the push).
    pub(crate) fn latest_mut(&mut self) -> Option<&mut Sample> {
        let n = self.buf.len();
        if n == 0 {
            return None;
        }
        let i = if n < self.capacity {
            n - 1
        } else {
            (self.head + self.capacity - 1) % self.capacity
        };
        self.buf.get_mut(i)
    }

    /// The sample before the newest.
    pub(crate) fn previous(&self) -> Option<&Sample> {
        let n = self.buf.len();
        if n < 2 {
            return None;
        }
        let i = if n < self.capacity {
            n - 2
        } else {
            (self.head + 2 * self.capacity - 2) % self.capacity
        };
        self.buf.get(i)
    }

    pub(crate) fn oldest(&self) -> Option<&Sample> {
        self.iter().next()
    }

    /// Whether every sample in a full window is from `frame` or later.
    pub(crate) fn full_since(&self, frame: u64) -> bool {
        self.is_full() && self.oldest().is_some_and(|s| s.frame >= frame)
    }

    pub(crate) fn max_q(&self) -> Option<f64> {
        self.iter().map(|s| s.q).reduce(f64::max)
    }

    /// (min, max) gripper width over the window.
    pub(crate) fn q_range(&self) -> Option<(f64, f64)> {
        self.iter()
            .map(|s| (s.q, s.q))
            .reduce(|(a, b), (c, d)| (a.min(c), b.max(d)))
    }

    /// Whether the gripper width over the newer half of the window (the newest sample included) spreads by
    /// at most `tol`: the fingers have stopped moving. `false` for an empty window.
    pub(crate) fn newer_half_q_settled(&self, tol: f64) -> bool {
        let skip = self.buf.len() / 2;
        self.iter()
            .skip(skip)
            .map(|s| (s.q, s.q))
            .reduce(|(a, b), (c, d)| (a.min(c), b.max(d)))
            .is_some_and(|(lo, hi)| hi - lo <= tol)
    }

    pub(crate) fn mean_ee_z(&self) -> Option<f64> {
        mean(self.iter().map(|s| s.ee.z))
    }

    /// Mean target position and how many samples saw it.
    pub(crate) fn mean_target(&self) -> Option<(Point3<f64>, usize)> {
        let (sum, n) = self
            .iter()
            .filter_map(|s| s.target)
            .fold((Vector3::zeros(), 0usize), |(acc, n), p| {
                (acc + p.coords, n + 1)
            });
        (n > 0).then(|| (Point3::from(sum / n as f64), n))
    }

    /// Mean target height over the newer half of the window (the newest sample included when the window
    /// holds one), if that half saw the target.
    pub(crate) fn newer_half_target_z(&self) -> Option<f64> {
        let skip = self.buf.len() / 2;
        mean(self.iter().skip(skip).filter_map(|s| s.target.map(|p| p.z)))
    }

    /// Distance between the mean target positions of the older and the newer half of the window, and the
    /// newer half's mean; `None` unless both halves saw the target.
    pub(crate) fn target_drift(&self) -> Option<(f64, Point3<f64>)> {
        let half = self.buf.len() / 2;
        let (mut a, mut na, mut b, mut nb) = (Vector3::zeros(), 0usize, Vector3::zeros(), 0usize);
        for (i, s) in self.iter().enumerate() {
            if let Some(p) = s.target {
                if i < half {
                    a += p.coords;
                    na += 1;
                } else {
                    b += p.coords;
                    nb += 1;
                }
            }
        }
        (na > 0 && nb > 0).then(|| {
            (
                (a / na as f64 - b / nb as f64).norm(),
                Point3::from(b / nb as f64),
            )
        })
    }
}

fn mean(values: impl Iterator<Item = f64>) -> Option<f64> {
    let (sum, n) = values.fold((0.0, 0usize), |(s, n), v| (s + v, n + 1));
    (n > 0).then(|| sum / n as f64)
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;

    fn s(frame: u64, z: f64, target: Option<f64>) -> Sample {
        Sample {
            frame,
            ee: Point3::new(0.0, 0.0, z),
            q: z,
            target: target.map(|t| Point3::new(0.0, 0.0, t)),
        }
    }

    #[test]
    fn ring_keeps_the_last_capacity_samples_in_order() {
        let mut w = Window::new(3);
        for f in 1..=5 {
            w.push(s(f, f as f64, None));
        }
        let frames: Vec<u64> = w.iter().map(|x| x.frame).collect();
        assert_eq!(frames, vec![3, 4, 5]);
        assert_eq!(w.previous().unwrap().frame, 4);
        assert_eq!(w.latest_mut().unwrap().frame, 5);
        assert!(w.full_since(3) && !w.full_since(4));
        assert_eq!(w.mean_ee_z(), Some(4.0));
        assert_eq!(w.q_range(), Some((3.0, 5.0)));
    }

    #[test]
    fn target_statistics_skip_frames_without_the_target() {
        let mut w = Window::new(4);
        w.push(s(1, 0.0, Some(1.0)));
        w.push(s(2, 0.0, None));
        w.push(s(3, 0.0, Some(3.0)));
        w.push(s(4, 0.0, Some(5.0)));
        let (m, n) = w.mean_target().unwrap();
        assert_eq!((m.z, n), (3.0, 3));
        assert_eq!(w.target_drift(), Some((3.0, Point3::new(0.0, 0.0, 4.0)))); // halves {1}, {3, 5}
        w.clear();
        assert!(w.mean_target().is_none() && w.target_drift().is_none());
    }
}
