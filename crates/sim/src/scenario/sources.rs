//! `[[discharge]]`, `[[feed]]`, `[[consume]]` and `[[fixed_bed]]`: where particles leave and
//! enter the bed, and the gas-only regions beside it (docs/physics.md, "Sources, sinks and fixed
//! beds"), with their checks.

use serde::{Deserialize, Serialize};

use super::validate::{rounded, Check, Checker, AXES};
use super::Scenario;

/// How far a fixed bed's face may lie off the domain's, as a fraction of the domain's extent:
/// rounding in a computed coordinate, not a box that stops short.
const FACE_TOLERANCE: f64 = 1e-9;

/// `[[discharge]]` and `[[consume]]`: particles whose centres lie in the box are removed at a
/// mass rate (`sim::sources` says in which order).
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Sink {
    /// Lower corner of the region, m.
    pub min: [f64; 3],
    /// Upper corner of the region, m.
    pub max: [f64; 3],
    /// kg/s.
    pub rate: f64,
    /// s: removal starts here (e.g. once the bed has settled); `None`: at 0 for a discharge, at
    /// the blast's start for a consume ([`Scenario::sink_start`]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub start: Option<f64>,
    /// A consume's zone within its box; `None`: the raceway when there is a tuyere, else the
    /// whole box ([`Scenario::consume_zone`]). Not a discharge's key.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub zone: Option<Zone>,
}

/// Where in its box a consume takes particles.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Zone {
    /// Anywhere in the box.
    Box,
    /// In the cells of the raceway and the layer of cells around it (`sim::sources`).
    Raceway,
}

impl Scenario {
    /// Time the blast starts: the earliest that an inlet blows (its `start`, or its schedule's
    /// first flow), `None` without an inlet or if none ever blows.
    pub fn blast_start(&self) -> Option<f64> {
        (self.gas.iter().flat_map(|g| g.inlet.iter()))
            .filter_map(|i| i.ramp().first_on())
            .reduce(f64::min)
    }

    /// When every inlet first reaches its full flow (the latest `start + ramp`, or schedule
    /// peak), `None` without gas.
    pub fn full_blast(&self) -> Option<f64> {
        let gas = self.gas.as_ref()?;
        Some(
            gas.inlet
                .iter()
                .map(|i| i.ramp().first_full())
                .fold(0.0, f64::max),
        )
    }

    /// Whether a `[[gas.inlet]]` is a tuyere.
    pub fn has_tuyere(&self) -> bool {
        (self.gas.iter().flat_map(|g| g.inlet.iter())).any(|i| i.is_tuyere())
    }

    /// A sink's start: as given, else 0 for a discharge and the blast's start for a consume
    /// (combustion needs the blast).
    pub fn sink_start(&self, sink: &Sink, consume: bool) -> f64 {
        sink.start.unwrap_or(if consume {
            self.blast_start().unwrap_or(0.0)
        } else {
            0.0
        })
    }

    /// A consume's zone: as given, else the raceway when the scenario has a tuyere.
    pub fn consume_zone(&self, sink: &Sink) -> Zone {
        sink.zone.unwrap_or(if self.has_tuyere() {
            Zone::Raceway
        } else {
            Zone::Box
        })
    }
}

/// `[[feed]]`: keeps the bed top over the region's horizontal extent at `stock_level` by adding
/// particles in the region.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Feed {
    /// Lower corner of the region, m.
    pub min: [f64; 3],
    /// Upper corner of the region, m.
    pub max: [f64; 3],
    /// Height the bed top is kept at, m; within the region's z-range.
    pub stock_level: f64,
    /// Diameter of the fed particles, m; `None` means `particles.diameter`.
    #[serde(default)]
    pub diameter: Option<f64>,
}

/// `[[fixed_bed]]`: a slab of the domain that only the gas enters, with a frozen voidage.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FixedBed {
    /// Lower corner, m.
    pub min: [f64; 3],
    /// Upper corner, m.
    pub max: [f64; 3],
    pub voidage: Voidage,
}

/// The voidage of a fixed bed: that of the initial particle bed, or a given number.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Voidage {
    Initial,
    Value(f64),
}

impl Serialize for Voidage {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        match self {
            Voidage::Initial => s.serialize_str("initial"),
            Voidage::Value(v) => s.serialize_f64(*v),
        }
    }
}

impl<'de> Deserialize<'de> for Voidage {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V;
        impl serde::de::Visitor<'_> for V {
            type Value = Voidage;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str("\"initial\" or a number in (0, 1]")
            }
            fn visit_f64<E: serde::de::Error>(self, v: f64) -> Result<Voidage, E> {
                Ok(Voidage::Value(v))
            }
            fn visit_i64<E: serde::de::Error>(self, v: i64) -> Result<Voidage, E> {
                Ok(Voidage::Value(v as f64))
            }
            fn visit_u64<E: serde::de::Error>(self, v: u64) -> Result<Voidage, E> {
                Ok(Voidage::Value(v as f64))
            }
            fn visit_str<E: serde::de::Error>(self, v: &str) -> Result<Voidage, E> {
                if v == "initial" {
                    Ok(Voidage::Initial)
                } else {
                    Err(E::invalid_value(serde::de::Unexpected::Str(v), &self))
                }
            }
        }
        d.deserialize_any(V)
    }
}

/// Which end of which axis a fixed bed takes: it spans the domain along the other two axes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Slab {
    /// 0 = x, 1 = y, 2 = z.
    pub axis: usize,
    /// True for the upper end of the axis.
    pub at_max: bool,
}

impl Slab {
    /// Face index in `dem`'s order (x-, x+, y-, y+, z-, z+) of the domain face the slab covers;
    /// the particles' wall at the slab's inner face has the same orientation.
    pub fn face_index(self) -> usize {
        2 * self.axis + usize::from(self.at_max)
    }
}

/// The box of the particles: the domain less the fixed beds, and which of its faces are the
/// fixed beds' inner faces (walls for particles whatever `domain.walls` says).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ParticleBox {
    pub min: [f64; 3],
    pub max: [f64; 3],
    /// By face index (x-, x+, y-, y+, z-, z+).
    pub slab_walls: [bool; 6],
}

impl ParticleBox {
    /// The first axis with walls on both faces (by `walls`, face index) along which the box is
    /// no wider than `diameter`, and its width: a sphere that wide would touch both walls.
    pub fn too_narrow_for(&self, walls: [bool; 6], diameter: f64) -> Option<(usize, f64)> {
        (0..3)
            .map(|a| (a, self.max[a] - self.min[a]))
            .find(|&(a, width)| walls[2 * a] && walls[2 * a + 1] && width <= diameter)
    }
}

/// Whether two boxes share a volume (touching faces do not count).
pub fn boxes_overlap(a: ([f64; 3], [f64; 3]), b: ([f64; 3], [f64; 3])) -> bool {
    (0..3).all(|k| a.0[k] < b.1[k] && b.0[k] < a.1[k])
}

impl FixedBed {
    /// Whether the box reaches the domain's lower and upper face along each axis.
    fn reaches(&self, dmin: [f64; 3], dmax: [f64; 3]) -> [(bool, bool); 3] {
        std::array::from_fn(|a| {
            let tol = FACE_TOLERANCE * (dmax[a] - dmin[a]);
            (
                (self.min[a] - dmin[a]).abs() <= tol,
                (self.max[a] - dmax[a]).abs() <= tol,
            )
        })
    }

    /// The slab this box is, or `None` if it does not span the domain along exactly two axes
    /// and touch one end of the third.
    pub fn slab(&self, dmin: [f64; 3], dmax: [f64; 3]) -> Option<Slab> {
        let r = self.reaches(dmin, dmax);
        let partial: Vec<usize> = (0..3).filter(|&a| !(r[a].0 && r[a].1)).collect();
        match partial[..] {
            [axis] if r[axis].0 => Some(Slab {
                axis,
                at_max: false,
            }),
            [axis] if r[axis].1 => Some(Slab { axis, at_max: true }),
            _ => None,
        }
    }
}

impl Scenario {
    /// Diameter of the particles of `feed.{i}`, m.
    pub fn feed_diameter(&self, i: usize) -> f64 {
        self.particles.diameter_of(self.feeds[i].diameter)
    }

    /// The domain less the fixed beds (on a validated scenario every fixed bed is a slab).
    pub fn particle_box(&self) -> ParticleBox {
        let (dmin, dmax) = (self.domain.min, self.domain.max);
        let mut b = ParticleBox {
            min: dmin,
            max: dmax,
            slab_walls: [false; 6],
        };
        for bed in &self.fixed_beds {
            let Some(s) = bed.slab(dmin, dmax) else {
                continue;
            };
            let a = s.axis;
            if s.at_max {
                b.max[a] = b.max[a].min(bed.min[a]);
            } else {
                b.min[a] = b.min[a].max(bed.max[a]);
            }
            b.slab_walls[s.face_index()] = true;
        }
        b
    }

    /// Which faces of the particles' box stop particles, by face index: the fixed beds' inner
    /// faces and `domain.walls`.
    pub fn particle_walls(&self) -> [bool; 6] {
        let mut walls = self.particle_box().slab_walls;
        for f in &self.domain.walls {
            walls[f.index()] = true;
        }
        walls
    }
}

/// The checks of the sources, sinks and fixed beds, after all the others.
impl Checker<'_> {
    pub(super) fn sources(&self) -> Check {
        let s = self.0;
        for (i, sink) in s.discharges.iter().enumerate() {
            let table = format!("discharge.{i}");
            self.sink(&table, sink)?;
            if sink.zone.is_some() {
                return self.fail(
                    &format!("{table}.zone"),
                    "only a consume has a zone: a discharge takes the lowest particles of its box"
                        .to_string(),
                );
            }
        }
        for (i, sink) in s.consumes.iter().enumerate() {
            let table = format!("consume.{i}");
            self.sink(&table, sink)?;
            if sink.zone == Some(Zone::Raceway) && !s.has_tuyere() {
                return self.fail(
                    &format!("{table}.zone"),
                    "\"raceway\" needs a tuyere (a [[gas.inlet]] with a center): there is no \
                     raceway without one; use \"box\""
                        .to_string(),
                );
            }
        }
        for i in 0..s.feeds.len() {
            self.feed(i)?;
        }
        self.sinks_clear_of_feeds()?;
        for i in 0..s.fixed_beds.len() {
            self.fixed_bed(i)?;
        }
        Ok(())
    }

    fn region(&self, table: &str, min: [f64; 3], max: [f64; 3]) -> Check {
        let (kmin, kmax) = (format!("{table}.min"), format!("{table}.max"));
        self.ordered(&kmin, min, &kmax, max)?;
        self.inside_domain(&kmin, min, "the corner")?;
        self.inside_domain(&kmax, max, "the corner")
    }

    fn sink(&self, table: &str, sink: &Sink) -> Check {
        self.region(table, sink.min, sink.max)?;
        self.positive(&format!("{table}.rate"), sink.rate)?;
        match sink.start {
            Some(t) => self.non_negative(&format!("{table}.start"), t),
            None => Ok(()),
        }
    }

    fn feed(&self, i: usize) -> Check {
        let (s, table) = (self.0, format!("feed.{i}"));
        let f = &s.feeds[i];
        let key = |k: &str| format!("{table}.{k}");
        self.region(&table, f.min, f.max)?;
        if let Some(d) = f.diameter {
            self.positive(&key("diameter"), d)?;
        }
        let d = s.feed_diameter(i);
        if let Some(a) = (0..3).find(|&a| f.max[a] - f.min[a] < d) {
            return self.fail(
                &table,
                format!(
                    "the region is {} m along {}, less than one fed particle ({d} m): nothing fits",
                    rounded(f.max[a] - f.min[a]),
                    AXES[a]
                ),
            );
        }
        let level = f.stock_level;
        self.finite(&key("stock_level"), level)?;
        let top = s.domain.max[2];
        if level > top {
            return self.fail(
                &key("stock_level"),
                format!("{level} m lies above the domain, whose top is z = {top} m"),
            );
        }
        if level < f.min[2] || level > f.max[2] {
            return self.fail(
                &key("stock_level"),
                format!(
                    "{level} m lies outside the feed region's z-range {} .. {} m: the feed \
                     inserts particles in its region to raise the bed top to the stock level",
                    f.min[2], f.max[2]
                ),
            );
        }
        for (j, other) in s.feeds[..i].iter().enumerate() {
            let column = |b: &Feed| ([b.min[0], b.min[1], 0.0], [b.max[0], b.max[1], 1.0]);
            if boxes_overlap(column(f), column(other)) {
                return self.fail(
                    &table,
                    format!(
                        "its column (the region's x-y extent, where it measures the bed top) \
                         overlaps that of feed.{j}"
                    ),
                );
            }
        }
        Ok(())
    }

    fn sinks_clear_of_feeds(&self) -> Check {
        let s = self.0;
        let sinks = s
            .discharges
            .iter()
            .enumerate()
            .map(|(i, k)| (format!("discharge.{i}"), k))
            .chain(
                s.consumes
                    .iter()
                    .enumerate()
                    .map(|(i, k)| (format!("consume.{i}"), k)),
            );
        for (table, sink) in sinks {
            for (j, f) in s.feeds.iter().enumerate() {
                if boxes_overlap((sink.min, sink.max), (f.min, f.max)) {
                    return self.fail(
                        &table,
                        format!(
                            "the region overlaps that of feed.{j}: particles would be removed as \
                             they are fed"
                        ),
                    );
                }
            }
        }
        Ok(())
    }

    fn fixed_bed(&self, i: usize) -> Check {
        let (s, table) = (self.0, format!("fixed_bed.{i}"));
        let bed = &s.fixed_beds[i];
        let Some(gas) = &s.gas else {
            return self.fail(
                &table,
                "a fixed bed is a region of the gas with frozen voidage, but there is no [gas] \
                 section"
                    .to_owned(),
            );
        };
        self.region(&table, bed.min, bed.max)?;
        let (dmin, dmax) = (s.domain.min, s.domain.max);
        let Some(slab) = bed.slab(dmin, dmax) else {
            return self.fail(&table, not_a_slab(bed.reaches(dmin, dmax)));
        };
        if let Voidage::Value(v) = bed.voidage {
            let key = format!("{table}.voidage");
            self.between(&key, v, 0.0, 1.0, false)?;
            if v < gas.min_voidage {
                return self.fail(
                    &key,
                    format!(
                        "{v} is below gas.min_voidage = {}, to which the void fraction is clamped",
                        gas.min_voidage
                    ),
                );
            }
        }
        self.fixed_bed_apart(i, slab)
    }

    /// A fixed bed overlaps no other fixed bed, source or sink, and no particle starts in it.
    fn fixed_bed_apart(&self, i: usize, slab: Slab) -> Check {
        let (s, table) = (self.0, format!("fixed_bed.{i}"));
        let bed = &s.fixed_beds[i];
        let own = (bed.min, bed.max);
        let others = s.fixed_beds[..i]
            .iter()
            .enumerate()
            .map(|(j, b)| (format!("fixed_bed.{j}"), b.min, b.max));
        let regions = s
            .discharges
            .iter()
            .enumerate()
            .map(|(j, b)| (format!("discharge.{j}"), b.min, b.max))
            .chain(
                s.consumes
                    .iter()
                    .enumerate()
                    .map(|(j, b)| (format!("consume.{j}"), b.min, b.max)),
            )
            .chain(
                s.feeds
                    .iter()
                    .enumerate()
                    .map(|(j, b)| (format!("feed.{j}"), b.min, b.max)),
            );
        for (other, min, max) in others.chain(regions) {
            if boxes_overlap(own, (min, max)) {
                return self.fail(
                    &table,
                    format!(
                        "overlaps {other}; particles never enter a fixed bed, so fixed beds must not \
                         overlap each other or a source or sink"
                    ),
                );
            }
        }
        for (k, fill) in s.particles.fill.iter().enumerate() {
            if boxes_overlap(own, (fill.min, fill.max)) {
                return self.fail(
                    &format!("particles.fill.{k}"),
                    format!("the region overlaps {table}, which particles never enter"),
                );
            }
        }
        for (k, ins) in s.particles.insert.iter().enumerate() {
            let (x, a) = (ins.position, slab.axis);
            let inside = if slab.at_max {
                x[a] > bed.min[a]
            } else {
                x[a] < bed.max[a]
            };
            if inside {
                return self.fail(
                    &format!("particles.insert.{k}.position"),
                    format!("{x:?} lies inside {table}, which particles never enter"),
                );
            }
        }
        Ok(())
    }
}

/// Why a fixed bed that reaches the domain's faces as `r` says (per axis: low end, high end) is
/// not a slab.
fn not_a_slab(r: [(bool, bool); 3]) -> String {
    let full: Vec<&str> = (0..3)
        .filter(|&a| r[a].0 && r[a].1)
        .map(|a| AXES[a])
        .collect();
    let why = if full.len() == 3 {
        "it covers the whole domain and leaves no room for particles".to_owned()
    } else {
        format!(
            "it spans the whole domain along {}",
            if full.is_empty() {
                "no axis".to_owned()
            } else {
                full.join(" and ")
            }
        )
    };
    format!(
        "a fixed bed must be a slab: span the whole domain along two axes and touch one end of \
         the third (e.g. x from 1.5 m to the far side, or a plenum z from the bottom to 0.05 m), \
         so that the particles see a smaller box; {why}"
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn voidage_reads_and_writes_initial_or_a_number() {
        #[derive(Deserialize, Serialize)]
        struct T {
            v: Voidage,
        }
        let read = |s: &str| toml::from_str::<T>(s).map(|t| t.v);
        assert_eq!(read("v = \"initial\"").unwrap(), Voidage::Initial);
        assert_eq!(read("v = 0.45").unwrap(), Voidage::Value(0.45));
        assert_eq!(read("v = 1").unwrap(), Voidage::Value(1.0));
        assert!(read("v = \"settled\"").is_err());
        assert!(read("v = true").is_err());
        let json = |v| serde_json::to_string(&T { v }).unwrap();
        assert_eq!(json(Voidage::Initial), r#"{"v":"initial"}"#);
        assert_eq!(json(Voidage::Value(0.5)), r#"{"v":0.5}"#);
    }

    #[test]
    fn slabs_span_two_axes_and_touch_one_end() {
        let (lo, hi) = ([0.0; 3], [3.0, 0.3, 4.0]);
        let bed = |min, max| FixedBed {
            min,
            max,
            voidage: Voidage::Initial,
        };
        let far = bed([1.5, 0.0, 0.0], [3.0, 0.3, 4.0]);
        assert_eq!(
            far.slab(lo, hi),
            Some(Slab {
                axis: 0,
                at_max: true
            })
        );
        let plenum = bed([0.0, 0.0, 0.0], [3.0, 0.3, 0.05]);
        assert_eq!(
            plenum.slab(lo, hi),
            Some(Slab {
                axis: 2,
                at_max: false
            })
        );
        // Off the faces by rounding only.
        let rounded = bed([1.5, 0.0, 1e-12], [3.0 - 1e-12, 0.3, 4.0]);
        assert_eq!(
            rounded.slab(lo, hi),
            Some(Slab {
                axis: 0,
                at_max: true
            })
        );
        for not in [
            bed([1.5, 0.0, 0.0], [3.0, 0.3, 3.9]),
            bed([1.0, 0.0, 0.0], [2.0, 0.3, 4.0]),
            bed([0.0, 0.0, 0.0], [3.0, 0.3, 4.0]),
        ] {
            assert_eq!(not.slab(lo, hi), None, "{:?}", not.min);
        }
        assert!(boxes_overlap((far.min, far.max), (plenum.min, plenum.max)));
        assert!(!boxes_overlap(
            (far.min, far.max),
            ([0.0; 3], [1.5, 0.3, 4.0])
        ));
    }
}
