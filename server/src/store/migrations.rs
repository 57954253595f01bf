//! Versioned schema migrations, tracked in `PRAGMA user_version`. Each entry
//! runs once, in its own transaction; never edit a released entry, append.

use rusqlite::Connection;

use super::StoreError;

/// Migration `i` brings the schema from version `i` to `i + 1`.
const MIGRATIONS: &[&str] = &[
    // 1: sessions and their append-only commissioning log.
    "CREATE TABLE sessions (
        id          TEXT PRIMARY KEY,
        name        TEXT NOT NULL,
        scenario    TEXT NOT NULL,          -- SPEC §7 document incl. the current controller
        param_set   INTEGER NOT NULL,       -- id of the current controller parameter set
        wizard_step TEXT NOT NULL,
        speed       REAL NOT NULL DEFAULT 1.0,
        created_ms  INTEGER NOT NULL,
        updated_ms  INTEGER NOT NULL,
        revision    INTEGER NOT NULL DEFAULT 1
    );
    CREATE TABLE log (
        session_id  TEXT NOT NULL REFERENCES sessions(id) ON DELETE CASCADE,
        seq         INTEGER NOT NULL,
        t_ms        INTEGER NOT NULL,
        kind        TEXT NOT NULL,
        param_set   INTEGER NOT NULL,
        data        TEXT NOT NULL,
        PRIMARY KEY (session_id, seq)
    );",
    // 2: measured traces of the real axis (issue #12), stored with their session.
    "CREATE TABLE measurements (
        session_id  TEXT NOT NULL REFERENCES sessions(id) ON DELETE CASCADE,
        id          INTEGER NOT NULL,
        name        TEXT NOT NULL,
        created_ms  INTEGER NOT NULL,
        samples     INTEGER NOT NULL,
        meta        TEXT NOT NULL,          -- mapping, import report, signal list (JSON)
        data        BLOB NOT NULL,          -- little-endian f64 columns (store/measurements.rs)
        PRIMARY KEY (session_id, id)
    );",
];

/// The schema version this build expects.
#[cfg(test)]
pub fn latest() -> i64 {
    MIGRATIONS.len() as i64
}

/// Apply every migration newer than the database's `user_version`.
pub fn migrate(conn: &mut Connection) -> Result<(), StoreError> {
    let current: i64 = conn.query_row("PRAGMA user_version", [], |r| r.get(0))?;
    for (i, sql) in MIGRATIONS.iter().enumerate().skip(current.max(0) as usize) {
        let tx = conn.transaction()?;
        tx.execute_batch(sql)?;
        // PRAGMA takes no bound parameters; the value is our own integer.
        tx.execute_batch(&format!("PRAGMA user_version = {}", i + 1))?;
        tx.commit()?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn migrates_fresh_database_to_latest_and_is_idempotent() {
        let mut conn = Connection::open_in_memory().unwrap();
        migrate(&mut conn).unwrap();
        migrate(&mut conn).unwrap();
        let v: i64 = conn
            .query_row("PRAGMA user_version", [], |r| r.get(0))
            .unwrap();
        assert_eq!(v, latest());
        let n: i64 = conn
            .query_row("SELECT COUNT(*) FROM sessions", [], |r| r.get(0))
            .unwrap();
        assert_eq!(n, 0);
    }
}
