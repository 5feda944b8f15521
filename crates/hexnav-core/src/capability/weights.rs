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
        meta.insert("layers".into(), self.mlp.layers.len().to_string());
        for (k, v) in &m.training {
            meta.insert(format!("train.{k}"), v.clone());
        }
        let bytes: Vec<(String, Vec<usize>, Vec<u8>)> = self
            .mlp
            .layers
            .iter()
            .enumerate()
            .flat_map(|(i, l)| {
                [
                    (
                        format!("layers.{i}.weight"),
                        vec![l.outputs, l.inputs],
                        l.weight.iter().flat_map(|v| v.to_le_bytes()).collect(),
                    ),
                    (
                        format!("layers.{i}.bias"),
                        vec![l.outputs],
                        l.bias
                            .iter()
                            .flat_map(|v| v.to_le_bytes())
                            .collect::<Vec<u8>>(),
                    ),
                ]
            })
            .collect();
        let views: Vec<(String, TensorView<'_>)> = bytes
            .iter()
            .map(|(name, shape, data)| {
                TensorView::new(Dtype::F32, shape.clone(), data)
                    .map(|v| (name.clone(), v))
                    .map_err(|e| CoreError::WeightFormat(e.to_string()))
            })
            .collect::<Result<_, _>>()?;
        safetensors::serialize(views, Some(meta))
            .map_err(|e| CoreError::WeightFormat(e.to_string()))
    }

    /// Loads weights from safetensors bytes, checking the metadata and shapes.
    pub fn from_safetensors(bytes: &[u8]) -> Result<Self, CoreError> {
        let (_, header) = SafeTensors::read_metadata(bytes)
            .map_err(|e| CoreError::WeightFormat(e.to_string()))?;
        let tensors =
            SafeTensors::deserialize(bytes).map_err(|e| CoreError::WeightFormat(e.to_string()))?;
        let meta = header.metadata().clone().unwrap_or_default();
        let format = meta_get(&meta, "format")?;
        if format != FORMAT {
            return Err(CoreError::WeightMetadata {
                key: "format".into(),
                problem: format!("expected {FORMAT}, found {format}"),
            });
        }
        let patch_size: usize = meta_parse(&meta, "patch_size")?;
        if patch_size % 2 == 0 || patch_size == 0 || patch_size > 15 {
            return Err(CoreError::WeightMetadata {
                key: "patch_size".into(),
                problem: format!("must be odd and at most 15, found {patch_size}"),
            });
        }
        let resolution_m = match meta_get(&meta, "resolution_m")? {
            "unitless" => None,
            _ => Some(meta_parse::<f32>(&meta, "resolution_m")?),
        };
        let scale_text = meta_get(&meta, "height_scale")?;
        let scale_text = if scale_text == "max_climb" {
            "max_climb*1"
        } else {
            scale_text
        };
        let height_scale = match scale_text.strip_prefix("max_climb*") {
            Some(fraction) => {
                let f: f32 = fraction.parse().map_err(|_| CoreError::WeightMetadata {
                    key: "height_scale".into(),
                    problem: format!("cannot parse the fraction in max_climb*{fraction}"),
                })?;
                if !(f.is_finite() && f > 0.0) {
                    return Err(CoreError::WeightMetadata {
                        key: "height_scale".into(),
                        problem: format!("fraction must be positive, found {f}"),
                    });
                }
                HeightScale::MaxClimb(f)
            }
            None => {
                let s: f32 = meta_parse(&meta, "height_scale")?;
                if !(s.is_finite() && s > 0.0) {
                    return Err(CoreError::WeightMetadata {
                        key: "height_scale".into(),
                        problem: format!("must be positive, found {s}"),
                    });
                }
                HeightScale::Metres(s)
            }
        };
        let clip: f32 = meta_parse(&meta, "clip")?;
        if !(clip.is_finite() && clip > 0.0) {
            return Err(CoreError::WeightMetadata {
                key: "clip".into(),
                problem: format!("must be positive and finite, found {clip}"),
            });
        }
        if let Some(r) = resolution_m {
            if !(r.is_finite() && r > 0.0) {
                return Err(CoreError::WeightMetadata {
                    key: "resolution_m".into(),
                    problem: format!("must be positive, found {r}"),
                });
            }
        }
        let n_layers: usize = meta_parse(&meta, "layers")?;
        if n_layers == 0 || n_layers * 2 > tensors.len() {
            return Err(CoreError::WeightMetadata {
                key: "layers".into(),
                problem: format!(
                    "{n_layers} layers, but the file holds {} tensors",
                    tensors.len()
                ),
            });
        }
        let mut training: Vec<(String, String)> = meta
            .iter()
            .filter_map(|(k, v)| k.strip_prefix("train.").map(|k| (k.to_string(), v.clone())))
            .collect();
        training.sort();
        let meta = ModelMeta {
            environment: meta_get(&meta, "environment")?.into(),
            mechanism: meta_get(&meta, "mechanism")?.into(),
            actions: meta_get(&meta, "actions")?.into(),
            patch_size,
            resolution_m,
            height_scale,
            clip,
            training,
        };
        let read = |name: &str, shape: &[usize]| -> Result<Vec<f32>, CoreError> {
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
        };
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
            layers.push(Dense {
                inputs,
                outputs,
                weight: read(&name, &[outputs, inputs])?,
                bias: read(&format!("layers.{i}.bias"), &[outputs])?,
            });
            inputs = outputs;
        }
        let model = Self {
            meta,
            mlp: Mlp { layers },
        };
        // The mechanism fixes the action set: names, count and patch size must fit it.
        let set = model
            .action_set()
            .ok_or_else(|| CoreError::WeightMetadata {
                key: "mechanism".into(),
                problem: format!(
                    "expected news, moore or hexapod (with a numeric resolution_m), found {}",
                    model.meta.mechanism
                ),
            })?;
        if set.names() != model.meta.actions {
            return Err(CoreError::WeightMetadata {
                key: "actions".into(),
                problem: format!(
                    "{} does not match mechanism {}",
                    model.meta.actions, model.meta.mechanism
                ),
            });
        }
        if patch_size < 2 * set.reach() + 1 {
            return Err(CoreError::WeightMetadata {
                key: "patch_size".into(),
                problem: format!("{patch_size} cannot hold moves of reach {}", set.reach()),
            });
        }
        let want = model.num_actions() * patch_size * patch_size;
        if model.mlp.outputs() != want {
            return Err(CoreError::WeightTensor {
                name: format!("layers.{}.weight", n_layers.saturating_sub(1)),
                problem: format!(
                    "{} outputs, but {} actions x {patch_size}^2 = {want}",
                    model.mlp.outputs(),
                    model.num_actions()
                ),
            });
        }
        Ok(model)
    }
}
