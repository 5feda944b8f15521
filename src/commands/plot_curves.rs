//! `hexnav plot-curves`: learning-curve CSVs to a PNG and a summary table.

use std::path::PathBuf;

use anyhow::Context;
use clap::Args;

use hexnav::plot;

use super::CliError;

/// Plot the learning curves that `hexnav train --end-to-end --curve` (or
/// `hexnav learning-curves`) wrote: validation %Error against epochs on a
/// log axis, one mean line and min-max band over seeds per model, and print
/// the comparison table.
#[derive(Debug, Args)]
pub struct PlotCurvesArgs {
    /// Curve CSVs (columns model, seed, epoch, valid_error_pct, ...).
    #[arg(required = true, num_args = 1..)]
    csv: Vec<PathBuf>,
    /// The PNG to write.
    #[arg(long, default_value = "curves.png")]
    png: PathBuf,
    /// Title above the plot.
    #[arg(long, default_value = "validation %Error, 15 x 15 mazes")]
    title: String,
}

pub fn run(args: PlotCurvesArgs) -> anyhow::Result<()> {
    let mut curves = Vec::new();
    for path in &args.csv {
        let bytes = super::read_file(path)?;
        let text = String::from_utf8(bytes)
            .map_err(|_| CliError::Input(format!("{}: not UTF-8 text", path.display())))?;
        let mut parsed = plot::parse_curves(&text)
            .map_err(|e| CliError::Input(format!("{}: {e}", path.display())))?;
        curves.append(&mut parsed);
    }
    plot::learning_curves_png(&curves, &args.title)?
        .save(&args.png)
        .with_context(|| format!("writing {}", args.png.display()))?;
    super::emit(&plot::markdown_table(&curves))?;
    super::emit(&format!("plot: {}", args.png.display()))?;
    Ok(())
}
