//! `mdrl report SWEEP_DIR`: the learning curves, the evaluation table and the comparisons of a
//! sweep, drawn from its run files (SVG, PNG, CSV and a Markdown summary).

use crate::cli::ReportArgs;

pub fn run(args: ReportArgs) -> Result<(), String> {
    let out = args.out.clone().unwrap_or_else(|| args.dir.join("report"));
    for path in crate::report::write_report(&args.dir, &out)? {
        println!("wrote {path}");
    }
    Ok(())
}
