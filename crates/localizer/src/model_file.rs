//! `model.json`, the model format of the localizer: 3D points (W, metres) with the façade
//! (plane) each lies on, an optional thesis-style reference descriptor (upright SURF at
//! [`Settings::descriptor_scale`](crate::Settings) on the point's Harris corner in a
//! reference frame, used by the semi-automatic initialisation), optional scale-invariant
//! SURF features (one per view the point was triangulated from, used by
//! [`Locator`](crate::locate::Locator)), the wireframe segments and faces for drawing.
//!
//! ```json
//! {"feature_kind": "surf-upright",
//!  "points": [{"p_w": [x, y, z], "facade": 0,
//!              "reference_px": [u, v], "descriptor": [64 numbers],
//!              "features": [{"view": 0, "px": [u, v], "scale": 2.1, "angle": 0,
//!                            "dark_blob": false, "descriptor": [64 numbers]}]}],
//!  "wireframe": [[[x, y, z], [x, y, z]], ...],
//!  "faces": [[[x, y, z], [x, y, z], [x, y, z], ...], ...]}
//! ```
//! Every key but `points` and `p_w` may be left out; unknown keys are refused, so that a
//! misspelt key is an error and not a silently different model.

use nalgebra::Vector3;
use relais_features::surf::{Descriptor, DESCRIPTOR_LEN};
use serde::{Deserialize, Serialize};
use std::fmt;

use crate::locate::{LocateModel, ModelFeature};
use crate::model_build::BuiltPoint;
use crate::ModelPoint;

/// How a model's `features` were described (they match only images described alike).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum FeatureKind {
    /// Upright SURF (U-SURF): no orientation; descriptors sampled at the nearest pixel.
    #[default]
    SurfUpright,
    /// SURF with its dominant orientation; descriptors sampled at the nearest pixel.
    Surf,
}

/// A SURF feature of a model point as seen in one view.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FeatureEntry {
    /// The view it was taken in.
    #[serde(default)]
    pub view: usize,
    /// Its pixel in that view.
    #[serde(default)]
    pub px: [f32; 2],
    /// SURF scale, px.
    pub scale: f32,
    /// Orientation, radians.
    #[serde(default)]
    pub angle: f32,
    /// Sign of the Laplacian.
    pub dark_blob: bool,
    /// 64 numbers.
    pub descriptor: Vec<f32>,
}

/// A model point.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PointEntry {
    /// Position, W m.
    pub p_w: [f64; 3],
    /// Façade (plane) index.
    #[serde(default)]
    pub facade: usize,
    /// Pixel in the reference frame of `descriptor`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub reference_px: Option<[f64; 2]>,
    /// Thesis-style reference descriptor (64 numbers), or empty.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub descriptor: Vec<f32>,
    /// Scale-invariant SURF features, one per view.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub features: Vec<FeatureEntry>,
}

/// A whole `model.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub struct ModelFile {
    /// Frame the reference descriptors were taken in.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub reference_frame: Option<usize>,
    /// How the `features` were described.
    #[serde(default)]
    pub feature_kind: FeatureKind,
    /// The points.
    pub points: Vec<PointEntry>,
    /// Wireframe segments, W m.
    #[serde(default)]
    pub wireframe: Vec<[[f64; 3]; 2]>,
    /// Planar faces as polygons, W m.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub faces: Vec<Vec<[f64; 3]>>,
}

/// What is wrong with a model, naming the field.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ModelFileError {
    /// Where, as a JSON path (`points[3].descriptor`).
    pub field: String,
    /// What.
    pub what: String,
}

impl fmt::Display for ModelFileError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if self.field.is_empty() {
            write!(f, "{}", self.what)
        } else {
            write!(f, "{}: {}", self.field, self.what)
        }
    }
}

impl std::error::Error for ModelFileError {}

fn error(field: impl Into<String>, what: impl Into<String>) -> ModelFileError {
    ModelFileError {
        field: field.into(),
        what: what.into(),
    }
}

fn descriptor(values: &[f32], field: &str) -> Result<Descriptor, ModelFileError> {
    let array: [f32; DESCRIPTOR_LEN] = values.try_into().map_err(|_| {
        error(
            field,
            format!("{DESCRIPTOR_LEN} numbers expected, {} given", values.len()),
        )
    })?;
    if !array.iter().all(|v| v.is_finite()) {
        return Err(error(field, "not finite"));
    }
    Ok(Descriptor(array))
}

impl ModelFile {
    /// Parses and validates `model.json` text.
    ///
    /// # Errors
    /// [`ModelFileError`] naming the field (or the JSON line and column).
    pub fn parse(text: &str) -> Result<ModelFile, ModelFileError> {
        let model: ModelFile = serde_json::from_str(text).map_err(|e| error("", e.to_string()))?;
        model.validate()?;
        Ok(model)
    }

    /// The JSON text.
    pub fn to_json(&self) -> String {
        serde_json::to_string_pretty(self).unwrap_or_default()
    }

    /// Checks every number and descriptor length.
    ///
    /// # Errors
    /// [`ModelFileError`] naming the first bad field.
    pub fn validate(&self) -> Result<(), ModelFileError> {
        if self.points.is_empty() {
            return Err(error("points", "the model has no point"));
        }
        for (i, p) in self.points.iter().enumerate() {
            if !p.p_w.iter().all(|v| v.is_finite()) {
                return Err(error(format!("points[{i}].p_w"), "not finite"));
            }
            if !p.descriptor.is_empty() {
                descriptor(&p.descriptor, &format!("points[{i}].descriptor"))?;
            }
            for (k, f) in p.features.iter().enumerate() {
                let field = format!("points[{i}].features[{k}]");
                descriptor(&f.descriptor, &format!("{field}.descriptor"))?;
                if !(f.scale > 0.0 && f.scale.is_finite() && f.angle.is_finite()) {
                    return Err(error(field, "scale must be positive, angle finite"));
                }
            }
        }
        let finite = |p: &[f64; 3]| p.iter().all(|v| v.is_finite());
        if let Some(i) = self
            .wireframe
            .iter()
            .position(|s| !(finite(&s[0]) && finite(&s[1])))
        {
            return Err(error(format!("wireframe[{i}]"), "not finite"));
        }
        for (i, f) in self.faces.iter().enumerate() {
            if f.len() < 3 || !f.iter().all(finite) {
                return Err(error(
                    format!("faces[{i}]"),
                    "a face needs 3 finite vertices at least",
                ));
            }
        }
        Ok(())
    }

    /// The model of single-image localisation: every point, every feature.
    ///
    /// # Errors
    /// [`ModelFileError`] when no point has a feature.
    pub fn locate_model(&self) -> Result<LocateModel, ModelFileError> {
        let mut model = LocateModel::default();
        for (i, p) in self.points.iter().enumerate() {
            model.points.push(Vector3::from(p.p_w));
            for (k, f) in p.features.iter().enumerate() {
                model.features.push(ModelFeature {
                    point: i,
                    descriptor: descriptor(&f.descriptor, &format!("points[{i}].features[{k}]"))?,
                    dark_blob: f.dark_blob,
                });
            }
        }
        if model.features.is_empty() {
            return Err(error(
                "points",
                "no point has SURF features (build the model with `relais model build`)",
            ));
        }
        Ok(model)
    }

    /// The model points of the tracking pipeline.
    ///
    /// # Errors
    /// [`ModelFileError`] for a descriptor of the wrong length.
    pub fn model_points(&self) -> Result<Vec<ModelPoint>, ModelFileError> {
        self.points
            .iter()
            .enumerate()
            .map(|(i, p)| {
                let descriptor = if p.descriptor.is_empty() {
                    None
                } else {
                    Some(descriptor(
                        &p.descriptor,
                        &format!("points[{i}].descriptor"),
                    )?)
                };
                Ok(ModelPoint {
                    p_w: Vector3::from(p.p_w),
                    plane: p.facade,
                    descriptor,
                })
            })
            .collect()
    }

    /// A model of triangulated points with their features.
    pub fn from_built(points: &[BuiltPoint], kind: FeatureKind) -> ModelFile {
        let points = points
            .iter()
            .map(|p| PointEntry {
                p_w: p.p_w.into(),
                facade: 0,
                reference_px: None,
                descriptor: Vec::new(),
                features: p
                    .observations
                    .iter()
                    .map(|o| FeatureEntry {
                        view: o.view,
                        px: o.feature.px,
                        scale: o.feature.scale,
                        angle: o.feature.angle,
                        dark_blob: o.feature.dark_blob,
                        descriptor: o.feature.descriptor.0.to_vec(),
                    })
                    .collect(),
            })
            .collect();
        ModelFile {
            reference_frame: None,
            feature_kind: kind,
            points,
            wireframe: Vec::new(),
            faces: Vec::new(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_simulators_model_reads() {
        let text = include_str!("../../../fixtures/scenario/default/model.json");
        let model = ModelFile::parse(text).unwrap();
        assert_eq!(model.points.len(), 31);
        assert!(!model.wireframe.is_empty());
        assert_eq!(model.model_points().unwrap().len(), 31);
        // No scale-invariant features: not a model to locate against.
        assert!(model.locate_model().is_err());
    }

    #[test]
    fn bad_models_name_their_field() {
        let e = ModelFile::parse(r#"{"points": []}"#).unwrap_err();
        assert_eq!(e.field, "points");
        let e = ModelFile::parse(r#"{"points": [{"p_w": [0, 0, 0], "descriptor": [1, 2]}]}"#)
            .unwrap_err();
        assert_eq!(e.field, "points[0].descriptor");
        let e =
            ModelFile::parse(r#"{"points": [{"p_w": [0, 0, 0]}], "wirefram": []}"#).unwrap_err();
        assert!(e.what.contains("unknown field"), "{e}");
        let e = ModelFile::parse(r#"{"points": [{"p_w": [0, 0]}]}"#).unwrap_err();
        assert!(e.to_string().contains("line 1"), "{e}");
    }

    #[test]
    fn a_model_round_trips() {
        let f = FeatureEntry {
            view: 1,
            px: [3.5, 4.0],
            scale: 2.0,
            angle: 0.0,
            dark_blob: true,
            descriptor: (0..64).map(|i| i as f32 / 64.0).collect(),
        };
        let model = ModelFile {
            points: vec![PointEntry {
                p_w: [1.0, 2.0, 3.0],
                facade: 0,
                reference_px: None,
                descriptor: Vec::new(),
                features: vec![f],
            }],
            wireframe: vec![[[0.0; 3], [1.0, 0.0, 0.0]]],
            ..ModelFile::default()
        };
        let back = ModelFile::parse(&model.to_json()).unwrap();
        assert_eq!(back, model);
        assert_eq!(back.locate_model().unwrap().features.len(), 1);
    }
}
