//! Printing eval's rows (a Markdown table or JSON lines) and writing the
//! policies of a row.

use super::*;

/// How the results are printed: a Markdown table, or JSON lines.
pub(super) struct Table {
    pub(super) env_name: &'static str,
    pub(super) mechanism_label: &'static str,
    pub(super) json: bool,
    pub(super) schedule: Schedule,
}

impl Table {
    pub(super) fn emit_row(&self, row: &Row, setting: &Setting<'_>) -> anyhow::Result<()> {
        let (env_name, mechanism_label) = (self.env_name, self.mechanism_label);
        let planner = setting.planner;
        let kernels_label = planner.label();
        let (rows_m, cols_m) = row.size;
        if self.json {
            return emit(
                &serde_json::json!({
                    "env": env_name,
                    "mechanism": mechanism_label,
                    "size": rows_m,
                    "cols": cols_m,
                    "n": row.n,
                    "states": row.score.states,
                    "pct_opt": row.score.pct_opt(),
                    "pct_suc": row.score.pct_suc(),
                    "plan_ms_median": row.plan_ms_median,
                    "kernels": kernels_label,
                    "prune": matches!(planner, Planner::Cin(_)).then_some(setting.kernel_options.prune_below),
                    "schedule": format!("{:?}", self.schedule).to_lowercase(),
                })
                .to_string(),
            );
        }
        let m = if rows_m == cols_m {
            rows_m.to_string()
        } else {
            format!("{rows_m}x{cols_m}")
        };
        let prune = match planner {
            Planner::Cin(_)
                if setting.kernel_options.prune_below != KernelOptions::default().prune_below =>
            {
                format!(" (prune {})", setting.kernel_options.prune_below)
            }
            _ => String::new(),
        };
        emit(&format!(
            "| {env_name} | {mechanism_label} | {m} | {} | {:.2} | {:.2} | {:.3} | {kernels_label}{prune} |",
            row.n,
            row.score.pct_opt(),
            row.score.pct_suc(),
            row.plan_ms_median,
        ))
    }
}

/// The row's policies as one `n x rows x cols` int8 `.npy`.
pub(super) fn write_policies(out: &std::path::Path, row: &Row) -> anyhow::Result<()> {
    let (rows_m, cols_m) = row.size;
    let flat: Vec<i8> = row
        .policies
        .iter()
        .flat_map(|p| p.as_slice().iter().copied())
        .collect();
    let bytes = formats::npy::write_npy_i8(&[row.policies.len(), rows_m, cols_m], &flat);
    std::fs::write(out, bytes).with_context(|| format!("writing {}", out.display()))
}
