//! `hydrotune serve` (SPEC §7.1): parse the configuration, refuse a
//! non-loopback bind without a token (generating one, as Jupyter does), bind,
//! print the URL and serve until SIGINT/SIGTERM.

use std::net::{IpAddr, SocketAddr};

use clap::Args;

use super::CliError;
use crate::config::{DEFAULT_PORT, Limits, ServerConfig, default_data_dir};

#[derive(Debug, Args)]
pub struct ServeArgs {
    /// Address to bind (loopback by default; anything else needs a token).
    #[arg(long, env = "HYDROTUNE_BIND", default_value = "127.0.0.1")]
    pub bind: String,
    /// TCP port (0 picks a free one; the URL line says which).
    #[arg(long, env = "HYDROTUNE_PORT", default_value_t = DEFAULT_PORT)]
    pub port: u16,
    /// Data directory holding the SQLite database
    /// [default: $XDG_DATA_HOME/hydrotune or ~/.local/share/hydrotune].
    #[arg(long, env = "HYDROTUNE_DATA_DIR")]
    pub data_dir: Option<std::path::PathBuf>,
    /// Access token; generated and printed when binding beyond loopback without one.
    #[arg(long, env = "HYDROTUNE_TOKEN", hide_env_values = true)]
    pub token: Option<String>,
    /// Extra browser origin allowed to make state-changing requests (repeatable).
    #[arg(
        long = "allow-origin",
        env = "HYDROTUNE_ALLOW_ORIGINS",
        value_delimiter = ','
    )]
    pub allow_origins: Vec<String>,
    /// Extra `Host` name the server answers to (repeatable; `NAME` for any
    /// port, `NAME:PORT`, `.example.org` for subdomains, `*` for any host).
    /// Loopback names and the bound IP are always allowed (DNS-rebinding guard).
    #[arg(
        long = "allow-host",
        env = "HYDROTUNE_ALLOW_HOSTS",
        value_delimiter = ','
    )]
    pub allow_hosts: Vec<String>,
    #[command(flatten)]
    pub limits: Limits,
}

pub fn run(args: ServeArgs) -> Result<(), CliError> {
    init_tracing();
    let ip: IpAddr = args
        .bind
        .parse()
        .map_err(|_| CliError::Invalid(format!("--bind: `{}` is not an IP address", args.bind)))?;
    let token = args
        .token
        .filter(|t| !t.is_empty())
        .or_else(|| (!ip.is_loopback()).then(generate_token));
    let bad_token = |t: &String| {
        t.len() < 16
            || !t
                .bytes()
                .all(|b| b.is_ascii_graphic() && b != b';' && b != b'&')
    };
    if token.as_ref().is_some_and(bad_token) {
        return Err(CliError::Invalid(
            "--token: use at least 16 printable characters without `;` or `&`".into(),
        ));
    }
    check_limits(&args.limits)?;
    let config = ServerConfig {
        data_dir: args.data_dir.unwrap_or_else(default_data_dir),
        token,
        allowed_origins: args.allow_origins,
        allowed_hosts: args.allow_hosts,
        bound: None,
        limits: args.limits,
    };
    let runtime = tokio::runtime::Runtime::new()
        .map_err(|e| CliError::Failed(format!("cannot start the runtime: {e}")))?;
    let deadline = std::time::Duration::from_secs_f64(config.limits.shutdown_timeout_s);
    let result = runtime.block_on(serve(config, SocketAddr::new(ip, args.port)));
    // Batch runs on blocking threads are cancelled at shutdown; never wait
    // longer than the deadline for one that has not noticed yet.
    runtime.shutdown_timeout(deadline);
    result
}

async fn serve(config: ServerConfig, addr: SocketAddr) -> Result<(), CliError> {
    let listener = tokio::net::TcpListener::bind(addr)
        .await
        .map_err(|e| CliError::Failed(format!("cannot bind {addr}: {e}")))?;
    let local = listener
        .local_addr()
        .map_err(|e| CliError::Failed(e.to_string()))?;
    print_banner(&config, local);
    crate::serve_with_listener(config, listener, crate::shutdown_signal())
        .await
        .map_err(|e| CliError::Failed(format!("{e:#}")))
}

/// The first stdout line is the URL (tests and scripts read it).
fn print_banner(config: &ServerConfig, local: SocketAddr) {
    let host = if local.ip().is_unspecified() {
        "127.0.0.1".to_string()
    } else {
        local.ip().to_string()
    };
    let host = if local.is_ipv6() && !host.starts_with('[') {
        format!("[{host}]")
    } else {
        host
    };
    let url = match &config.token {
        Some(t) => format!("http://{host}:{}/?token={t}", local.port()),
        None => format!("http://{host}:{}/", local.port()),
    };
    // A reader that stops after the first line (`| head -1`) must not take
    // the server down: the banner is best effort (never a panic, SPEC §7.1).
    use std::io::Write;
    let mut out = std::io::stdout().lock();
    let _ = writeln!(out, "hydrotune serving at {url}")
        .and_then(|()| writeln!(out, "data directory: {}", config.data_dir.display()))
        .and_then(|()| out.flush());
}

fn check_limits(l: &Limits) -> Result<(), CliError> {
    let bad = |f: &str, r: &str| Err(CliError::Invalid(format!("--{f}: must be {r}")));
    if l.max_live == 0 {
        return bad("max-live", "at least 1");
    }
    if l.frame_rate_hz == 0 || l.frame_rate_hz > 240 {
        return bad("frame-rate-hz", "in 1..=240");
    }
    if l.sample_rate_hz == 0 || l.sample_rate_hz > 1000 {
        return bad("sample-rate-hz", "in 1..=1000 (the control rate)");
    }
    if !(l.max_speed.is_finite() && l.max_speed >= 1.0) {
        return bad("max-speed", "a number ≥ 1");
    }
    if !(l.max_sim_duration_s.is_finite() && l.max_sim_duration_s > 0.0) {
        return bad("max-sim-duration-s", "a positive number");
    }
    if l.max_sim_steps == 0 {
        return bad("max-sim-steps", "at least 1");
    }
    if l.max_cycle_rows == 0 {
        return bad("max-cycle-rows", "at least 1");
    }
    if l.stream_buffer == 0 {
        return bad("stream-buffer", "at least 1");
    }
    if l.max_viewers == 0 {
        return bad("max-viewers", "at least 1");
    }
    if l.max_connections == 0 {
        return bad("max-connections", "at least 1");
    }
    let seconds = [
        ("idle-connection-timeout-s", l.idle_connection_timeout_s),
        ("header-read-timeout-s", l.header_read_timeout_s),
        ("body-read-timeout-s", l.body_read_timeout_s),
        ("shutdown-timeout-s", l.shutdown_timeout_s),
    ];
    for (flag, v) in seconds {
        if !(v.is_finite() && (0.01..=86_400.0).contains(&v)) {
            return bad(flag, "a number of seconds in 0.01..=86400");
        }
    }
    Ok(())
}

fn generate_token() -> String {
    let bytes: [u8; 24] = rand::random();
    bytes.iter().map(|b| format!("{b:02x}")).collect()
}

fn init_tracing() {
    use tracing_subscriber::EnvFilter;
    let filter = EnvFilter::try_from_env("HYDROTUNE_LOG")
        .unwrap_or_else(|_| EnvFilter::new("info,tower_http=warn"));
    let _ = tracing_subscriber::fmt()
        .with_env_filter(filter)
        .with_writer(std::io::stderr)
        .try_init();
}
