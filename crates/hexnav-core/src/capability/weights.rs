//! The weight format: safetensors with hexnav's `__metadata__` (environment,
//! actions, patch size, resolution, normalisation, training facts), written
//! and read with every field checked.

use super::*;

pub(super) fn meta_get<'a>(
    map: &'a HashMap<String, String>,
    key: &str,
) -> Result<&'a str, CoreError> {
    map.get(key)
        .map(String::as_str)
        .ok_or(CoreError::WeightMetadata {
            key: key.into(),
            problem: "missing".into(),
        })
}

pub(super) fn meta_parse<T: std::str::FromStr>(
    map: &HashMap<String, String>,
    key: &str,
) -> Result<T, CoreError> {
    let v = meta_get(map, key)?;
    v.parse().map_err(|_| CoreError::WeightMetadata {
        key: key.into(),
        problem: format!("cannot parse {v:?}"),
    })
}

/// Named F32 tensors (`(name, shape, values)`, row-major) and metadata as
/// safetensors bytes.
pub fn serialize_f32(
    tensors: &[(String, Vec<usize>, &[f32])],
    meta: HashMap<String, String>,
) -> Result<Vec<u8>, CoreError> {
    let bytes: Vec<Vec<u8>> = tensors
        .iter()
        .map(|(_, _, values)| values.iter().flat_map(|v| v.to_le_bytes()).collect())
        .collect();
    let views: Vec<(String, TensorView<'_>)> = tensors
        .iter()
        .zip(&bytes)
        .map(|((name, shape, _), data)| {
            TensorView::new(Dtype::F32, shape.clone(), data)
                .map(|v| (name.clone(), v))
                .map_err(|e| CoreError::WeightFormat(e.to_string()))
        })
        .collect::<Result<_, _>>()?;
    safetensors::serialize(views, Some(meta)).map_err(|e| CoreError::WeightFormat(e.to_string()))
}

impl CapabilityModel {
    /// Serialises to safetensors bytes with the metadata in `__metadata__`.
    pub fn to_safetensors(&self) -> Result<Vec<u8>, CoreError> {
        let m = &self.meta;
        let mut meta: HashMap<String, String> = HashMap::new();
        meta.insert("format".into(), FORMAT.into());
        meta.insert("environment".into(), m.environment.clone());
        meta.insert("mechanism".into(), m.mechanism.clone());
        meta.insert("actions".into(), m.actions.clone());
        meta.insert("patch_size".into(), m.patch_size.to_string());
        meta.insert(
            "resolution_m".into(),
            m.resolution_m.map_or("unitless".into(), |r| r.to_string()),
        );
        meta.insert(
            "height_scale".into(),
            match m.height_scale {
                HeightScale::MaxClimb(fraction) => format!("max_climb*{fraction}"),
                HeightScale::Metres(s) => s.to_string(),
            },
        );
        meta.insert("clip".into(), m.clip.to_string());
        meta.insert(
            "input".into(),
            "F*F heights (h - h_centre) / height_scale clipped to +-clip (+clip where no ground), then F*F ground mask".into(),
        );
        meta.insert(
            "output".into(),
            "per action (in `actions` order) F*F logits, softmax over the neighbourhood".into(),
        );
        meta.insert("layers".into(), self.mlp.layers().len().to_string());
        for (k, v) in &m.training {
            meta.insert(format!("train.{k}"), v.clone());
        }
        let tensors: Vec<(String, Vec<usize>, &[f32])> = self
            .mlp
            .layers()
            .iter()
            .enumerate()
            .flat_map(|(i, l)| {
                [
                    (
                        format!("layers.{i}.weight"),
                        vec![l.outputs(), l.inputs()],
                        l.weight(),
                    ),
                    (format!("layers.{i}.bias"), vec![l.outputs()], l.bias()),
                ]
            })
            .collect();
        serialize_f32(&tensors, meta)
    }

    /// Loads weights from safetensors bytes, checking the metadata and shapes.
    pub fn from_safetensors(bytes: &[u8]) -> Result<Self, CoreError> {
        let (_, header) = SafeTensors::read_metadata(bytes)
            .map_err(|e| CoreError::WeightFormat(e.to_string()))?;
        let tensors =
            SafeTensors::deserialize(bytes).map_err(|e| CoreError::WeightFormat(e.to_string()))?;
        let map = header.metadata().clone().unwrap_or_default();
        let meta = read_meta(&map)?;
        let n_layers: usize = meta_parse(&map, "layers")?;
        if n_layers == 0 || n_layers > tensors.len() / 2 {
            return Err(bad_meta(
                "layers",
                format!(
                    "{n_layers} layers, but the file holds {} tensors",
                    tensors.len()
                ),
            ));
        }
        let layers = read_layers(&tensors, n_layers, meta.patch_size)?;
        let model = Self {
            meta,
            mlp: Mlp::new(layers)?,
        };
        model.check_fits_mechanism()?;
        Ok(model)
    }

    /// The mechanism fixes the action set: names, count and patch size must
    /// fit it, and the last layer must give one patch of logits per action.
    fn check_fits_mechanism(&self) -> Result<(), CoreError> {
        let m = &self.meta;
        let set = self.action_set().ok_or_else(|| {
            bad_meta(
                "mechanism",
                format!(
                    "expected news, moore or hexapod (with a numeric resolution_m), found {}",
                    m.mechanism
                ),
            )
        })?;
        if set.names() != m.actions {
            return Err(bad_meta(
                "actions",
                format!("{} does not match mechanism {}", m.actions, m.mechanism),
            ));
        }
        let patch_size = m.patch_size;
        if patch_size < 2 * set.reach() + 1 {
            return Err(bad_meta(
                "patch_size",
                format!("{patch_size} cannot hold moves of reach {}", set.reach()),
            ));
        }
        let want = self.num_actions() * patch_size * patch_size;
        if self.mlp.outputs() != want {
            return Err(CoreError::WeightTensor {
                name: format!(
                    "layers.{}.weight",
                    self.mlp.layers().len().saturating_sub(1)
                ),
                problem: format!(
                    "{} outputs, but {} actions x {patch_size}^2 = {want}",
                    self.mlp.outputs(),
                    self.num_actions()
                ),
            });
        }
        Ok(())
    }
}

fn bad_meta(key: &str, problem: String) -> CoreError {
    CoreError::WeightMetadata {
        key: key.into(),
        problem,
    }
}

/// A metadata value that must be positive and finite.
fn positive(key: &str, value: f32, problem: &str) -> Result<f32, CoreError> {
    if value.is_finite() && value > 0.0 {
        Ok(value)
    } else {
        Err(bad_meta(key, format!("{problem}, found {value}")))
    }
}

/// The model's metadata, every field checked.
fn read_meta(map: &HashMap<String, String>) -> Result<ModelMeta, CoreError> {
    let format = meta_get(map, "format")?;
    if format != FORMAT {
        return Err(bad_meta(
            "format",
            format!("expected {FORMAT}, found {format}"),
        ));
    }
    let patch_size: usize = meta_parse(map, "patch_size")?;
    if patch_size % 2 == 0 || patch_size == 0 || patch_size > 15 {
        return Err(bad_meta(
            "patch_size",
            format!("must be odd and at most 15, found {patch_size}"),
        ));
    }
    let resolution_m = match meta_get(map, "resolution_m")? {
        "unitless" => None,
        _ => Some(meta_parse::<f32>(map, "resolution_m")?),
    };
    let height_scale = read_height_scale(map)?;
    let clip = positive(
        "clip",
        meta_parse(map, "clip")?,
        "must be positive and finite",
    )?;
    if let Some(r) = resolution_m {
        positive("resolution_m", r, "must be positive")?;
    }
    let mut training: Vec<(String, String)> = map
        .iter()
        .filter_map(|(k, v)| k.strip_prefix("train.").map(|k| (k.to_string(), v.clone())))
        .collect();
    training.sort();
    Ok(ModelMeta {
        environment: meta_get(map, "environment")?.into(),
        mechanism: meta_get(map, "mechanism")?.into(),
        actions: meta_get(map, "actions")?.into(),
        patch_size,
        resolution_m,
        height_scale,
        clip,
        training,
    })
}

/// `height_scale`: `max_climb` (a fraction of 1), `max_climb*<fraction>` or
/// metres.
fn read_height_scale(map: &HashMap<String, String>) -> Result<HeightScale, CoreError> {
    let text = meta_get(map, "height_scale")?;
    let text = if text == "max_climb" {
        "max_climb*1"
    } else {
        text
    };
    match text.strip_prefix("max_climb*") {
        Some(fraction) => {
            let f: f32 = fraction.parse().map_err(|_| {
                bad_meta(
                    "height_scale",
                    format!("cannot parse the fraction in max_climb*{fraction}"),
                )
            })?;
            positive("height_scale", f, "fraction must be positive").map(HeightScale::MaxClimb)
        }
        None => positive(
            "height_scale",
            meta_parse(map, "height_scale")?,
            "must be positive",
        )
        .map(HeightScale::Metres),
    }
}

/// One F32 tensor of exactly `shape`.
fn read_tensor(
    tensors: &SafeTensors<'_>,
    name: &str,
    shape: &[usize],
) -> Result<Vec<f32>, CoreError> {
    let t = tensors.tensor(name).map_err(|_| CoreError::WeightTensor {
        name: name.into(),
        problem: "missing".into(),
    })?;
    if t.dtype() != Dtype::F32 || t.shape() != shape {
        return Err(CoreError::WeightTensor {
            name: name.into(),
            problem: format!(
                "expected F32 {shape:?}, found {:?} {:?}",
                t.dtype(),
                t.shape()
            ),
        });
    }
    Ok(t.data()
        .chunks_exact(4)
        .map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]]))
        .collect())
}

/// The dense layers, each taking the previous one's outputs (the first the
/// `2 * F * F` patch inputs).
fn read_layers(
    tensors: &SafeTensors<'_>,
    n_layers: usize,
    patch_size: usize,
) -> Result<Vec<Dense>, CoreError> {
    let mut layers = Vec::with_capacity(n_layers);
    let mut inputs = 2 * patch_size * patch_size;
    for i in 0..n_layers {
        let name = format!("layers.{i}.weight");
        let shape = tensors
            .tensor(&name)
            .map_err(|_| CoreError::WeightTensor {
                name: name.clone(),
                problem: "missing".into(),
            })?
            .shape()
            .to_vec();
        if shape.len() != 2 || shape[1] != inputs || shape[0] == 0 || shape[0] > MAX_WIDTH {
            return Err(CoreError::WeightTensor {
                name,
                problem: format!("expected [_, {inputs}], found {shape:?}"),
            });
        }
        let outputs = shape[0];
        layers.push(Dense::new(
            inputs,
            outputs,
            read_tensor(tensors, &name, &[outputs, inputs])?,
            read_tensor(tensors, &format!("layers.{i}.bias"), &[outputs])?,
        )?);
        inputs = outputs;
    }
    Ok(layers)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_layer_count_past_the_tensors_is_an_error_not_an_overflow() {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("../../params/capability-maze-moore.safetensors");
        let bytes = std::fs::read(path).unwrap();
        let (_, header) = SafeTensors::read_metadata(&bytes).unwrap();
        let tensors = SafeTensors::deserialize(&bytes).unwrap();
        let owned: Vec<(String, Vec<usize>, Vec<f32>)> = tensors
            .tensors()
            .into_iter()
            .map(|(name, view)| {
                let values = view
                    .data()
                    .chunks_exact(4)
                    .map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]]))
                    .collect();
                (name, view.shape().to_vec(), values)
            })
            .collect();
        let views: Vec<(String, Vec<usize>, &[f32])> = owned
            .iter()
            .map(|(n, s, v)| (n.clone(), s.clone(), &v[..]))
            .collect();
        for layers in [u64::MAX.to_string(), (1u64 << 63).to_string(), "0".into()] {
            let mut meta = header.metadata().clone().unwrap_or_default();
            meta.insert("layers".into(), layers.clone());
            let file = serialize_f32(&views, meta).unwrap();
            assert!(
                CapabilityModel::from_safetensors(&file).is_err(),
                "{layers} layers"
            );
        }
    }
}
