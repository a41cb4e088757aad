//! An in-memory waveform: a shared time axis (s) and named channels with units.

use crate::error::{Error, Result};

/// One named channel of a waveform.
#[derive(Debug, Clone, PartialEq)]
pub struct Channel {
    /// Signal name, e.g. `v(load_a)`.
    pub name: String,
    /// Unit, e.g. `V` or `A` (may be empty).
    pub unit: String,
    /// Samples, one per time point (unit: `unit`).
    pub values: Vec<f64>,
}

/// A set of channels sampled at common, strictly increasing times.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Waveform {
    /// Sample times, s, strictly increasing (steps need not be uniform).
    pub time: Vec<f64>,
    /// The channels, each with `time.len()` samples.
    pub channels: Vec<Channel>,
}

impl Waveform {
    /// An empty waveform with the given channel names and units (same length; pass `""` for no unit).
    pub fn with_channels(names: &[&str], units: &[&str]) -> Self {
        let channels = names
            .iter()
            .enumerate()
            .map(|(i, n)| Channel {
                name: (*n).to_string(),
                unit: units.get(i).copied().unwrap_or("").to_string(),
                values: Vec::new(),
            })
            .collect();
        Waveform {
            time: Vec::new(),
            channels,
        }
    }

    /// Append one row: time (s) and one value per channel.
    pub fn push(&mut self, t: f64, values: &[f64]) -> Result<()> {
        check_row(
            self.time.len() + 1,
            self.time.last().copied(),
            t,
            values,
            self.channels.len(),
        )?;
        self.time.push(t);
        for (c, v) in self.channels.iter_mut().zip(values) {
            c.values.push(*v);
        }
        Ok(())
    }

    /// The channel names in order.
    pub fn names(&self) -> Vec<&str> {
        self.channels.iter().map(|c| c.name.as_str()).collect()
    }

    /// The channel called `name` (exact match first, then ASCII case-insensitive).
    pub fn channel(&self, name: &str) -> Result<&Channel> {
        self.channels
            .iter()
            .find(|c| c.name == name)
            .or_else(|| {
                self.channels
                    .iter()
                    .find(|c| c.name.eq_ignore_ascii_case(name))
            })
            .ok_or_else(|| Error::UnknownSignal {
                name: name.to_string(),
                available: self.names().join(", "),
            })
    }

    /// The samples of the channel called `name`.
    pub fn signal(&self, name: &str) -> Result<&[f64]> {
        self.channel(name).map(|c| c.values.as_slice())
    }
}

/// Check one row before it is stored or written: time finite and increasing, right length.
pub(crate) fn check_row(
    row: usize,
    prev: Option<f64>,
    t: f64,
    values: &[f64],
    n: usize,
) -> Result<()> {
    if values.len() != n {
        return Err(Error::BadSample {
            row,
            message: format!("{} values given, {n} channels declared", values.len()),
        });
    }
    if !t.is_finite() {
        return Err(Error::BadSample {
            row,
            message: format!("time {t} is not finite"),
        });
    }
    if let Some(p) = prev {
        if t <= p {
            return Err(Error::BadSample {
                row,
                message: format!("time {t} s is not after the previous {p} s"),
            });
        }
    }
    Ok(())
}
