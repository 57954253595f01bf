//! `hydrotune import DATA.csv --map MAP`: parse a measured trace (issue #12)
//! as the server would and print the import report as JSON (rows, period,
//! signals, issues row by row). Exit 2 with one line naming row and column
//! when the file is refused. Also the file reader of `identify`/`compare`.

use std::io::{IsTerminal, Read};
use std::path::{Path, PathBuf};

use clap::Args;
use trace_import::{ColumnMap, ImportOptions, Imported};

use super::CliError;

/// Options shared by every command that reads a measurement file.
#[derive(Debug, Clone, Args)]
pub struct MeasurementArgs {
    /// Column mapping, e.g. `t=Time:ms,x=Pos:mm,xr=Ref:mm,u=Cmd:%,pa=pA:bar`
    /// (or `rate=1000` instead of `t=`); units: s ms us, m mm um,
    /// Pa kPa bar MPa, % 1 V mA mA420.
    #[arg(long, value_name = "MAP")]
    pub map: String,
    /// CSV separator: `,` `;` or `tab` (default: detected from the header).
    #[arg(long, value_name = "SEP")]
    pub delimiter: Option<String>,
    /// Accept decimal commas (`1,5`) even with a `,` separator in quotes.
    #[arg(long)]
    pub decimal_comma: bool,
}

#[derive(Debug, Args)]
pub struct ImportArgs {
    /// Measured trace (CSV or JSON).
    pub data: PathBuf,
    #[command(flatten)]
    pub measurement: MeasurementArgs,
}

pub fn run(args: ImportArgs) -> Result<(), CliError> {
    let imported = read_measurement(&args.data, &args.measurement)?;
    let report = serde_json::to_string_pretty(&imported.report)
        .map_err(|e| CliError::Failed(e.to_string()))?;
    super::print_stdout(&(report + "\n"))
}

/// Read and import a measurement file; refuses files over the size cap
/// before reading them.
pub fn read_measurement(path: &Path, args: &MeasurementArgs) -> Result<Imported, CliError> {
    let options = options(args)?;
    let bytes = read_capped(path, options.max_bytes)?;
    let show = std::io::stderr().is_terminal() && bytes.len() > 8 * 1024 * 1024;
    let mut progress = |p: trace_import::Progress| {
        if show {
            eprint!(
                "\rimporting: {} rows, {} %",
                p.rows,
                100 * p.bytes_read / p.bytes_total.max(1)
            );
        }
    };
    let out = trace_import::import(&bytes, &options, &mut progress);
    if show {
        eprintln!();
    }
    out.map_err(|e| CliError::Invalid(format!("{}: {e}", path.display())))
}

fn options(args: &MeasurementArgs) -> Result<ImportOptions, CliError> {
    let map = ColumnMap::parse(&args.map).map_err(|e| CliError::Invalid(format!("--map: {e}")))?;
    let mut options = ImportOptions::new(map);
    options.decimal_comma = args.decimal_comma.then_some(true);
    options.delimiter = match args.delimiter.as_deref() {
        None => None,
        Some(",") => Some(b','),
        Some(";") => Some(b';'),
        Some("tab") | Some("\t") => Some(b'\t'),
        Some(other) => {
            return Err(CliError::Invalid(format!(
                "--delimiter must be ',', ';' or 'tab', got '{other}'"
            )));
        }
    };
    Ok(options)
}

fn read_capped(path: &Path, max: usize) -> Result<Vec<u8>, CliError> {
    let cannot =
        |e: std::io::Error| CliError::Invalid(format!("{}: cannot read: {e}", path.display()));
    let file = std::fs::File::open(path).map_err(cannot)?;
    let len = file.metadata().map_err(cannot)?.len();
    if len > max as u64 {
        return Err(CliError::Invalid(format!(
            "{}: the input is {len} bytes, more than the limit of {max} bytes",
            path.display()
        )));
    }
    let mut bytes = Vec::with_capacity(len as usize);
    // take(): a file that grows while we read stays within the cap.
    file.take(max as u64 + 1)
        .read_to_end(&mut bytes)
        .map_err(cannot)?;
    Ok(bytes)
}
