//! Request guards: the `Host` check (DNS rebinding: only the loopback names,
//! the bound IP and `--allow-host` names are answered), the access token
//! (required when one is configured, always when bound beyond loopback), the
//! Origin check on WebSocket handshakes and state-changing requests (no CSRF,
//! no cross-site WebSocket hijacking), and the security headers of every
//! response.

use axum::extract::{Request, State};
use axum::http::{HeaderMap, HeaderName, HeaderValue, Method, StatusCode, header};
use axum::middleware::Next;
use axum::response::{IntoResponse, Response};
use tower_http::set_header::SetResponseHeaderLayer;

use super::error::ApiError;
use crate::config::ServerConfig;
use crate::state::AppState;

/// Cookie that carries the token for browser pages and WebSockets; the
/// bound port is appended (`hydrotune_token_8737`) because browsers share
/// cookies across the ports of one host, so two instances would otherwise
/// overwrite each other's token.
pub const TOKEN_COOKIE: &str = "hydrotune_token";

/// Name of the token cookie of a server bound as in `config`.
pub fn token_cookie_name(config: &ServerConfig) -> String {
    match config.bound {
        Some(addr) => format!("{TOKEN_COOKIE}_{}", addr.port()),
        None => TOKEN_COOKIE.to_string(),
    }
}

/// Names every configuration answers to (their A/AAAA records cannot be
/// re-pointed by a web page, unlike an attacker's own domain).
const LOOPBACK_NAMES: [&str; 3] = ["localhost", "127.0.0.1", "[::1]"];

/// DNS-rebinding guard, the outermost request check: a page served from
/// `evil.example` whose name is re-resolved to 127.0.0.1 reaches this server
/// with `Host: evil.example:PORT`, so only the loopback names, the bound IP
/// (any IP literal when bound to 0.0.0.0/::, since an IP cannot be rebound)
/// and `--allow-host` names are answered, each with the bound port. Requests
/// without any `Host` (HTTP/1.0 tools, in-process tests) pass: browsers
/// always send one.
pub async fn check_host(State(state): State<AppState>, req: Request, next: Next) -> Response {
    let authority = req.uri().authority().map(|a| a.as_str().to_string());
    let host = req
        .headers()
        .get(header::HOST)
        .map(|v| v.to_str().unwrap_or("\u{fffd}").to_string());
    for given in [authority, host].into_iter().flatten() {
        if !host_allowed(&state.config, &given, 80) {
            return misdirected(&given).into_response();
        }
    }
    next.run(req).await
}

fn misdirected(host: &str) -> ApiError {
    let shown: String = host.chars().take(100).collect();
    ApiError::new(
        StatusCode::MISDIRECTED_REQUEST,
        "unknown_host",
        format!(
            "this server does not answer to Host `{shown}` (loopback names and the bound \
             address only); start with --allow-host NAME to permit a name"
        ),
    )
}

/// Is `authority` (`name[:port]`, port defaulting to `default_port`) one this
/// server answers to?
pub fn host_allowed(config: &ServerConfig, authority: &str, default_port: u16) -> bool {
    let Some((name, port)) = split_authority(authority) else {
        return false;
    };
    let port = port.unwrap_or(default_port);
    let own_port = config.bound.is_none_or(|b| b.port() == port);
    (own_port && is_own_name(config, &name))
        || config
            .allowed_hosts
            .iter()
            .any(|p| host_pattern_matches(p, &name, port))
}

/// Lower-case name (IPv6 in brackets, trailing dot dropped) and port.
fn split_authority(a: &str) -> Option<(String, Option<u16>)> {
    let a = a.trim().to_ascii_lowercase();
    if a.is_empty() || a.contains(['@', '/', '\\', ' ']) {
        return None;
    }
    let (name, port) = if let Some(rest) = a.strip_prefix('[') {
        let end = rest.find(']')?;
        let name = format!("[{}]", &rest[..end]);
        match &rest[end + 1..] {
            "" => (name, None),
            p => (name, Some(p.strip_prefix(':')?.parse().ok()?)),
        }
    } else {
        match a.split_once(':') {
            Some((n, p)) => (n.to_string(), Some(p.parse().ok()?)),
            None => (a.clone(), None),
        }
    };
    let name = name.strip_suffix('.').unwrap_or(&name).to_string();
    (!name.is_empty()).then_some((name, port))
}

fn is_own_name(config: &ServerConfig, name: &str) -> bool {
    if LOOPBACK_NAMES.contains(&name) {
        return true;
    }
    let literal = name
        .strip_prefix('[')
        .and_then(|n| n.strip_suffix(']'))
        .unwrap_or(name)
        .parse::<std::net::IpAddr>()
        .ok();
    match (config.bound.map(|b| b.ip()), literal) {
        (Some(bound), Some(ip)) => bound.is_unspecified() || bound == ip,
        _ => false,
    }
}

/// `--allow-host` patterns: `*` (any), `.example.org` (it and subdomains),
/// `name:port` (exactly), `name` (any port).
fn host_pattern_matches(pattern: &str, name: &str, port: u16) -> bool {
    let p = pattern.trim().to_ascii_lowercase();
    if p == "*" {
        return true;
    }
    if let Some(domain) = p.strip_prefix('.') {
        return name == domain || name.ends_with(&format!(".{domain}"));
    }
    match split_authority(&p) {
        Some((n, Some(pp))) => n == name && pp == port,
        Some((n, None)) => n == name,
        None => false,
    }
}

/// Reject requests without the configured token (`/healthz` is always open).
/// A valid `?token=` is turned into an HttpOnly cookie, as Jupyter does, so
/// the wizard's own requests and WebSockets carry it.
pub async fn require_token(State(state): State<AppState>, req: Request, next: Next) -> Response {
    let Some(expected) = state.config.token.clone() else {
        return next.run(req).await;
    };
    if req.uri().path() == "/healthz" {
        return next.run(req).await;
    }
    let cookie_name = token_cookie_name(&state.config);
    let from_query = query_token(req.uri().query());
    let ok = from_query.as_deref().is_some_and(|t| same(t, &expected))
        || header_token(req.headers(), &cookie_name).is_some_and(|t| same(&t, &expected));
    if !ok {
        return ApiError::new(
            StatusCode::UNAUTHORIZED,
            "unauthorized",
            "missing or wrong token: send `Authorization: Bearer <token>` or open the URL printed at start-up",
        )
        .into_response();
    }
    let mut resp = next.run(req).await;
    if from_query.is_some() {
        let cookie = format!("{cookie_name}={expected}; HttpOnly; SameSite=Strict; Path=/");
        if let Ok(v) = HeaderValue::from_str(&cookie) {
            resp.headers_mut().append(header::SET_COOKIE, v);
        }
    }
    resp
}

fn query_token(query: Option<&str>) -> Option<String> {
    query?
        .split('&')
        .find_map(|kv| kv.strip_prefix("token="))
        .map(str::to_string)
}

fn header_token(h: &HeaderMap, cookie_name: &str) -> Option<String> {
    let bearer = h
        .get(header::AUTHORIZATION)
        .and_then(|v| v.to_str().ok())
        .and_then(|v| v.strip_prefix("Bearer "))
        .map(|t| t.trim().to_string());
    bearer.or_else(|| cookie(h, cookie_name))
}

fn cookie(h: &HeaderMap, name: &str) -> Option<String> {
    h.get_all(header::COOKIE)
        .iter()
        .filter_map(|v| v.to_str().ok())
        .flat_map(|v| v.split(';'))
        .filter_map(|kv| kv.trim().split_once('='))
        .find(|(k, _)| *k == name)
        .map(|(_, v)| v.to_string())
}

/// Constant-time comparison (no early exit on the first differing byte).
fn same(a: &str, b: &str) -> bool {
    let (a, b) = (a.as_bytes(), b.as_bytes());
    a.len() == b.len() && a.iter().zip(b).fold(0u8, |acc, (x, y)| acc | (x ^ y)) == 0
}

/// Browsers send `Origin` on WebSocket handshakes and on POST/PATCH/DELETE.
/// It must name a host this server answers to (the same rule as `Host`,
/// never the request's own `Host`, which a rebinding page controls) or an
/// origin allowed with `--allow-origin`. Requests without `Origin` (curl,
/// scripts) pass unless the browser marks them cross-site.
pub async fn check_origin(State(state): State<AppState>, req: Request, next: Next) -> Response {
    if needs_origin_check(&req)
        && let Err(e) = origin_allowed(req.headers(), &state.config)
    {
        return e.into_response();
    }
    next.run(req).await
}

fn needs_origin_check(req: &Request) -> bool {
    let safe = matches!(*req.method(), Method::GET | Method::HEAD | Method::OPTIONS);
    let upgrade = req
        .headers()
        .get(header::UPGRADE)
        .and_then(|v| v.to_str().ok())
        .is_some_and(|v| v.eq_ignore_ascii_case("websocket"));
    !safe || upgrade
}

fn origin_allowed(h: &HeaderMap, config: &ServerConfig) -> Result<(), ApiError> {
    let refuse = |why: String| ApiError::forbidden("forbidden_origin", why);
    let Some(origin) = h.get(header::ORIGIN).and_then(|v| v.to_str().ok()) else {
        let site = h.get("sec-fetch-site").and_then(|v| v.to_str().ok());
        return match site {
            Some("cross-site") => Err(refuse("cross-site request refused".into())),
            _ => Ok(()),
        };
    };
    if config
        .allowed_origins
        .iter()
        .any(|a| a.trim_end_matches('/').eq_ignore_ascii_case(origin))
    {
        return Ok(());
    }
    let lower = origin.to_ascii_lowercase();
    let own = [("http://", 80), ("https://", 443)]
        .into_iter()
        .find_map(|(scheme, port)| Some((lower.strip_prefix(scheme)?, port)))
        .is_some_and(|(authority, port)| host_allowed(config, authority, port));
    if own {
        return Ok(());
    }
    let shown: String = origin.chars().take(100).collect();
    Err(refuse(format!(
        "origin {shown} is not this server; start with --allow-origin to permit it"
    )))
}

/// Security headers, set unless a handler already chose its own.
pub fn header_layers() -> Vec<SetResponseHeaderLayer<HeaderValue>> {
    const CSP: &str = "default-src 'self'; script-src 'self'; style-src 'self' 'unsafe-inline'; \
        img-src 'self' data: blob:; connect-src 'self'; object-src 'none'; base-uri 'none'; \
        frame-ancestors 'none'; form-action 'self'";
    let pairs: [(&str, &str); 6] = [
        ("content-security-policy", CSP),
        ("x-content-type-options", "nosniff"),
        ("x-frame-options", "DENY"),
        ("referrer-policy", "no-referrer"),
        ("cross-origin-opener-policy", "same-origin"),
        ("cross-origin-resource-policy", "same-origin"),
    ];
    pairs
        .into_iter()
        .map(|(k, v)| {
            SetResponseHeaderLayer::if_not_present(
                HeaderName::from_static(k),
                HeaderValue::from_static(v),
            )
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn headers(pairs: &[(&'static str, &'static str)]) -> HeaderMap {
        let mut h = HeaderMap::new();
        for (k, v) in pairs {
            h.insert(HeaderName::from_static(k), HeaderValue::from_static(v));
        }
        h
    }

    fn bound(addr: &str, hosts: &[&str]) -> ServerConfig {
        let mut c = ServerConfig::new(std::env::temp_dir());
        c.bound = Some(addr.parse().unwrap());
        c.allowed_hosts = hosts.iter().map(|h| h.to_string()).collect();
        c
    }

    #[test]
    fn only_loopback_names_the_bound_ip_and_allowed_hosts_are_answered() {
        let c = bound("127.0.0.1:8737", &[]);
        for ok in [
            "127.0.0.1:8737",
            "localhost:8737",
            "LocalHost.:8737",
            "[::1]:8737",
        ] {
            assert!(host_allowed(&c, ok, 80), "{ok}");
        }
        for bad in [
            "evil.example:8737",
            "127.0.0.1:8738",
            "localhost",
            "127.0.0.2:8737",
            "::1:8737",
            "user@localhost:8737",
            "",
        ] {
            assert!(!host_allowed(&c, bad, 80), "{bad}");
        }
        let any = bound(
            "0.0.0.0:8737",
            &["axis.example", ".plant.example", "ide:9000"],
        );
        assert!(
            host_allowed(&any, "192.168.1.7:8737", 80),
            "IP literals cannot be rebound"
        );
        assert!(!host_allowed(&any, "evil.example:8737", 80));
        assert!(
            host_allowed(&any, "axis.example", 80),
            "a NAME matches any port"
        );
        assert!(host_allowed(&any, "a.plant.example:443", 80));
        assert!(host_allowed(&any, "ide:9000", 80) && !host_allowed(&any, "ide:9001", 80));
        let v6 = bound("[::1]:8737", &[]);
        assert!(host_allowed(&v6, "[::1]:8737", 80) && !host_allowed(&v6, "[::2]:8737", 80));
        assert!(host_allowed(&bound("10.0.0.5:80", &[]), "10.0.0.5", 80));
        assert!(host_allowed(
            &bound("127.0.0.1:1", &["*"]),
            "anything:5",
            80
        ));
    }

    #[test]
    fn origin_must_be_an_allowed_host_not_the_requests_own_host() {
        let c = bound("127.0.0.1:8737", &[]);
        let own = headers(&[
            ("host", "127.0.0.1:8737"),
            ("origin", "http://localhost:8737"),
        ]);
        assert!(origin_allowed(&own, &c).is_ok());
        let rebound = headers(&[
            ("host", "evil.example:8737"),
            ("origin", "http://evil.example:8737"),
        ]);
        assert!(
            origin_allowed(&rebound, &c).is_err(),
            "Origin = Host is not enough"
        );
        let evil = headers(&[
            ("host", "127.0.0.1:8737"),
            ("origin", "http://evil.example"),
        ]);
        assert!(origin_allowed(&evil, &c).is_err());
        let mut listed = c.clone();
        listed.allowed_origins = vec!["http://evil.example".into()];
        assert!(origin_allowed(&evil, &listed).is_ok());
        let other_port = headers(&[("origin", "http://127.0.0.1:9999")]);
        assert!(origin_allowed(&other_port, &c).is_err());
        let null = headers(&[("host", "127.0.0.1:8737"), ("origin", "null")]);
        assert!(origin_allowed(&null, &c).is_err());
        let script = headers(&[("host", "127.0.0.1:8737")]);
        assert!(origin_allowed(&script, &c).is_ok());
        let cross = headers(&[("host", "h"), ("sec-fetch-site", "cross-site")]);
        assert!(origin_allowed(&cross, &c).is_err());
    }

    #[test]
    fn token_sources_and_comparison() {
        assert_eq!(query_token(Some("a=1&token=xyz")).as_deref(), Some("xyz"));
        let c = bound("127.0.0.1:8737", &[]);
        assert_eq!(token_cookie_name(&c), "hydrotune_token_8737");
        let h = headers(&[("cookie", "a=b; hydrotune_token_8737=t0k")]);
        assert_eq!(
            header_token(&h, "hydrotune_token_8737").as_deref(),
            Some("t0k")
        );
        let other = headers(&[("cookie", "hydrotune_token_9000=t0k")]);
        assert_eq!(header_token(&other, "hydrotune_token_8737"), None);
        let h = headers(&[("authorization", "Bearer abc")]);
        assert_eq!(header_token(&h, "x").as_deref(), Some("abc"));
        assert!(same("abc", "abc") && !same("abc", "abd") && !same("abc", "ab"));
    }
}
