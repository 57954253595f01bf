//! Persistence: one SQLite database (WAL, `synchronous=FULL`) owned by a
//! dedicated thread (ECOSYSTEM: rusqlite is synchronous). Async code sends
//! closures to that thread and awaits their result, so no request ever blocks
//! the executor and every acknowledged change is committed before the reply.

pub mod measurements;
mod migrations;
pub mod sessions;

use std::path::Path;
use std::sync::mpsc;

use rusqlite::Connection;
use thiserror::Error;
use tokio::sync::oneshot;

pub use sessions::{LogEntry, LogOrder, SessionRecord, SessionScenario};

/// A failure of the persistence layer.
#[derive(Debug, Error)]
pub enum StoreError {
    #[error("database error: {0}")]
    Sqlite(#[from] rusqlite::Error),
    #[error("stored JSON is corrupt: {0}")]
    Json(#[from] serde_json::Error),
    #[error("database thread has stopped")]
    Closed,
    #[error("could not create the data directory {path}: {cause}")]
    DataDir { path: String, cause: std::io::Error },
}

type Job = Box<dyn FnOnce(&mut Connection) + Send>;

/// Cloneable handle to the database thread.
#[derive(Clone)]
pub struct Store {
    tx: mpsc::Sender<Job>,
    /// `cycle_metrics` rows kept per session (`--max-cycle-rows`).
    max_cycle_rows: i64,
}

impl Store {
    /// Open (creating if needed) `dir/hydrotune.sqlite3` and migrate it.
    pub fn open(dir: &Path) -> Result<Self, StoreError> {
        std::fs::create_dir_all(dir).map_err(|cause| StoreError::DataDir {
            path: dir.display().to_string(),
            cause,
        })?;
        let conn = Connection::open(dir.join("hydrotune.sqlite3"))?;
        Self::from_connection(conn)
    }

    /// An in-memory database (unit tests).
    pub fn open_in_memory() -> Result<Self, StoreError> {
        Self::from_connection(Connection::open_in_memory()?)
    }

    fn from_connection(mut conn: Connection) -> Result<Self, StoreError> {
        configure(&conn)?;
        migrations::migrate(&mut conn)?;
        let (tx, rx) = mpsc::channel::<Job>();
        std::thread::Builder::new()
            .name("hydrotune-db".into())
            .spawn(move || {
                // Runs until every Store handle is dropped.
                for job in rx {
                    job(&mut conn);
                }
            })
            .map_err(|_| StoreError::Closed)?;
        Ok(Self {
            tx,
            max_cycle_rows: sessions::MAX_CYCLE_ROWS_PER_SESSION,
        })
    }

    /// Keep only the newest `n` (≥ 1) `cycle_metrics` rows per session.
    pub fn with_max_cycle_rows(mut self, n: usize) -> Self {
        self.max_cycle_rows = i64::try_from(n.max(1)).unwrap_or(i64::MAX);
        self
    }

    /// Queue `f` without waiting (callers outside the async runtime, such
    /// as the live threads' per-cycle log entries). Failures are logged.
    pub fn submit<F>(&self, f: F)
    where
        F: FnOnce(&mut Connection) -> Result<(), StoreError> + Send + 'static,
    {
        let job: Job = Box::new(move |conn| {
            if let Err(e) = f(conn) {
                tracing::warn!("background database write failed: {e}");
            }
        });
        if self.tx.send(job).is_err() {
            tracing::warn!("database thread has stopped; background write dropped");
        }
    }

    /// Run `f` on the database thread and await its result.
    pub async fn call<T, F>(&self, f: F) -> Result<T, StoreError>
    where
        T: Send + 'static,
        F: FnOnce(&mut Connection) -> Result<T, StoreError> + Send + 'static,
    {
        let (done, wait) = oneshot::channel();
        let job: Job = Box::new(move |conn| {
            let _ = done.send(f(conn));
        });
        self.tx.send(job).map_err(|_| StoreError::Closed)?;
        wait.await.map_err(|_| StoreError::Closed)?
    }
}

/// WAL for concurrent readers and crash safety; FULL sync so a committed
/// transaction survives even a power cut, not only SIGKILL.
fn configure(conn: &Connection) -> Result<(), StoreError> {
    conn.pragma_update(None, "journal_mode", "WAL")?;
    conn.pragma_update(None, "synchronous", "FULL")?;
    conn.pragma_update(None, "foreign_keys", "ON")?;
    conn.busy_timeout(std::time::Duration::from_secs(5))?;
    Ok(())
}

/// Milliseconds since the Unix epoch (timestamps in the database and the API).
pub fn now_ms() -> i64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.as_millis() as i64)
        .unwrap_or(0)
}
