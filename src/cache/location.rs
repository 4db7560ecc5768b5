//! Where a cache lives: a path (SQLite) or a `postgres://` URL (PostgreSQL). The URL's password
//! is kept only inside the client configuration; everything printable is redacted.

use std::ffi::OsStr;
use std::fmt;
use std::path::PathBuf;
use std::str::FromStr;

use super::CacheError;

/// TLS for a PostgreSQL cache (`sslmode=` in the URL).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SslMode {
    /// Plain TCP (or a Unix socket).
    Disable,
    /// TLS when the server offers it, else plain (the client library's default).
    Prefer,
    /// TLS, and the server certificate must verify against the system roots (or `sslrootcert`).
    /// `verify-ca` and `verify-full` mean the same here: rustls always checks the host name.
    Require,
}

/// A parsed `postgres://` location.
#[derive(Clone)]
pub struct PgUrl {
    /// The client configuration (holds the password; its `Debug` redacts it).
    pub config: postgres::Config,
    pub sslmode: SslMode,
    /// A PEM file of root certificates to trust instead of the system's.
    pub sslrootcert: Option<PathBuf>,
    redacted: String,
}

impl PgUrl {
    /// The URL without its password.
    pub fn redacted(&self) -> &str {
        &self.redacted
    }
}

impl fmt::Debug for PgUrl {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_tuple("PgUrl").field(&self.redacted).finish()
    }
}

impl fmt::Display for PgUrl {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.redacted)
    }
}

/// A cache location.
#[derive(Clone, Debug)]
pub enum Location {
    Sqlite(PathBuf),
    Postgres(Box<PgUrl>),
}

impl fmt::Display for Location {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Location::Sqlite(p) => write!(f, "{}", p.display()),
            Location::Postgres(u) => f.write_str(u.redacted()),
        }
    }
}

/// Does this location name a PostgreSQL database?
pub fn is_postgres(s: &str) -> bool {
    s.starts_with("postgres://") || s.starts_with("postgresql://")
}

/// `s` with anything between `scheme://user:` and `@` replaced, for messages about a URL that
/// did not parse.
pub fn redact(s: &str) -> String {
    let Some(start) = s.find("://").map(|i| i + 3) else { return s.to_string() };
    let rest = &s[start..];
    let Some(at) = rest.rfind('@') else { return s.to_string() };
    match rest[..at].find(':') {
        Some(colon) => format!("{}{}{}", &s[..start], &rest[..colon], &rest[at..]),
        None => s.to_string(),
    }
}

impl Location {
    /// A path, or a `postgres://user[:password]@host[:port]/db[?sslmode=...]` URL.
    pub fn parse(s: &OsStr) -> Result<Location, CacheError> {
        match s.to_str() {
            Some(text) if is_postgres(text) => Ok(Location::Postgres(Box::new(parse_url(text)?))),
            _ => Ok(Location::Sqlite(PathBuf::from(s))),
        }
    }

    /// Is this a PostgreSQL location?
    pub fn is_postgres(&self) -> bool {
        matches!(self, Location::Postgres(_))
    }
}

fn parse_url(text: &str) -> Result<PgUrl, CacheError> {
    let bad = |what: String| CacheError::BadLocation { location: redact(text), what };
    let mut url = url::Url::parse(text).map_err(|e| bad(e.to_string()))?;
    let mut sslmode = SslMode::Prefer;
    let mut sslrootcert = None;
    let mut kept: Vec<(String, String)> = Vec::new();
    for (k, v) in url.query_pairs() {
        match k.as_ref() {
            "sslmode" => {
                sslmode = match v.as_ref() {
                    "disable" => SslMode::Disable,
                    "allow" | "prefer" => SslMode::Prefer,
                    "require" | "verify-ca" | "verify-full" => SslMode::Require,
                    other => {
                        return Err(bad(format!(
                            "sslmode={other} is not one of disable, allow, prefer, require, \
                             verify-ca, verify-full"
                        )))
                    }
                }
            }
            "sslrootcert" => sslrootcert = Some(PathBuf::from(v.as_ref())),
            _ => kept.push((k.into_owned(), v.into_owned())),
        }
    }
    let redacted = {
        let mut r = url.clone();
        let _ = r.set_password(None);
        r.to_string()
    };
    if kept.is_empty() {
        url.set_query(None);
    } else {
        url.query_pairs_mut().clear().extend_pairs(kept.iter());
    }
    let mut config = postgres::Config::from_str(url.as_str()).map_err(|e| bad(e.to_string()))?;
    if config.get_password().is_none() {
        if let Some(pw) = std::env::var_os("PGPASSWORD").filter(|p| !p.is_empty()) {
            config.password(pw.as_encoded_bytes());
        }
    }
    if config.get_dbname().is_none() {
        return Err(bad("no database name: give postgres://user@host:port/DATABASE".into()));
    }
    config.ssl_mode(match sslmode {
        SslMode::Disable => postgres::config::SslMode::Disable,
        SslMode::Prefer => postgres::config::SslMode::Prefer,
        SslMode::Require => postgres::config::SslMode::Require,
    });
    Ok(PgUrl { config, sslmode, sslrootcert, redacted })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn passwords_never_reach_the_printable_forms() {
        let l = Location::parse(OsStr::new(
            "postgres://robot:s3cret@db.example:5433/cogent?sslmode=require&application_name=x",
        ))
        .expect("parses");
        let Location::Postgres(u) = &l else { panic!("not postgres") };
        assert_eq!(u.sslmode, SslMode::Require);
        for shown in [l.to_string(), format!("{l:?}"), format!("{:?}", u.config)] {
            assert!(!shown.contains("s3cret"), "{shown}");
        }
        assert!(l.to_string().starts_with("postgres://robot@db.example:5433/cogent"), "{l}");
        assert_eq!(redact("postgres://a:pw@h/db"), "postgres://a@h/db");
        let err =
            Location::parse(OsStr::new("postgres://a:pw@h:notaport/db")).expect_err("bad port");
        assert!(!err.to_string().contains("pw@"), "{err}");
        let err = Location::parse(OsStr::new("postgres://a:pw@h/db?sslmode=maybe"))
            .expect_err("bad sslmode");
        assert!(err.to_string().contains("sslmode=maybe") && !err.to_string().contains("pw"));
        assert!(matches!(
            Location::parse(OsStr::new("/tmp/x.sqlite")).expect("path"),
            Location::Sqlite(_)
        ));
    }
}
