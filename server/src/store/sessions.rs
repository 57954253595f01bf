//! Session rows and the append-only commissioning log. Parameterised SQL
//! only; every read-modify-write runs inside one transaction on the DB thread.

use rusqlite::{OptionalExtension, Row, Transaction, params};
use std::borrow::Cow;

use serde::{Deserialize, Serialize};
use serde_json::Value;
use sim_core::ScenarioError;
use sim_core::control::ControllerConfig;
use sim_core::scenario::raw::{RawAxis, RawScenario};
use utoipa::ToSchema;

use super::{Store, StoreError, now_ms};
use crate::log::{LogEvent, LogKind};

/// A stored session (the wizard's state of one axis).
#[derive(Debug, Clone, PartialEq)]
pub struct SessionRecord {
    pub id: String,
    pub name: String,
    /// SPEC §7 scenario document, including the current controller.
    pub scenario: SessionScenario,
    /// Id of the current controller parameter set (= log seq that set it).
    pub param_set: i64,
    pub wizard_step: String,
    /// Live-simulation speed-up (1 = real time).
    pub speed: f64,
    pub created_ms: i64,
    pub updated_ms: i64,
    /// Incremented on every change.
    pub revision: i64,
}

/// A session's scenario (SPEC §7) as typed values: the user's document in
/// its serde form, the controller a [`ControllerConfig`]. Serialised, it is
/// the document (keys in [`RawScenario`]'s order, omitted optional fields
/// still omitted), so what the user sent round-trips.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(untagged)]
pub enum SessionScenario {
    /// Boxed: a document is large, and most records are passed by value.
    Document(Box<RawScenario>),
    /// A stored row that no longer reads as a document (written by an
    /// older version, or edited by hand): kept and shown as stored;
    /// validating it names what is wrong, and a new scenario replaces it.
    Unrecognised(Value),
}

impl SessionScenario {
    /// The typed document when `value` is one, else the value as it is.
    pub fn from_value(value: Value) -> Self {
        match RawScenario::deserialize(&value) {
            Ok(raw) => Self::Document(Box::new(raw)),
            Err(_) => Self::Unrecognised(value),
        }
    }

    /// The document's serde form, or the error (with its JSON path) that
    /// says why it is not one.
    pub fn raw(&self) -> Result<Cow<'_, RawScenario>, ScenarioError> {
        match self {
            Self::Document(raw) => Ok(Cow::Borrowed(raw)),
            Self::Unrecognised(v) => RawScenario::from_value(v).map(Cow::Owned),
        }
    }

    /// The controller section; `None` for an unrecognised document.
    pub fn controller(&self) -> Option<&ControllerConfig> {
        match self {
            Self::Document(raw) => Some(&raw.controller),
            Self::Unrecognised(_) => None,
        }
    }

    /// The `axis` section; `None` for an unrecognised document.
    pub fn axis(&self) -> Option<&RawAxis> {
        match self {
            Self::Document(raw) => Some(&raw.axis),
            Self::Unrecognised(_) => None,
        }
    }

    /// The `axis` section to change in place; `None` as for [`Self::axis`].
    pub fn axis_mut(&mut self) -> Option<&mut RawAxis> {
        match self {
            Self::Document(raw) => Some(&mut raw.axis),
            Self::Unrecognised(_) => None,
        }
    }

    /// The scenario with its controller replaced. An unrecognised document
    /// gets the section set and is read again (its controller may have
    /// been what no longer read).
    pub fn with_controller(&self, controller: &ControllerConfig) -> Self {
        match self {
            Self::Document(raw) => Self::Document(Box::new(RawScenario {
                controller: controller.clone(),
                ..(**raw).clone()
            })),
            Self::Unrecognised(v) => {
                let mut v = v.clone();
                if let (Some(obj), Ok(c)) = (v.as_object_mut(), serde_json::to_value(controller)) {
                    obj.insert("controller".into(), c);
                }
                Self::from_value(v)
            }
        }
    }
}

/// Order of [`Store::read_log`] results.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum LogOrder {
    #[default]
    OldestFirst,
    NewestFirst,
}

/// A page of the log and the cursor of the next one (`None`: no more).
#[derive(Debug)]
pub struct LogPage {
    pub entries: Vec<LogEntry>,
    /// Pass as `after` (oldest first) or `before` (newest first) for the next page.
    pub next: Option<i64>,
}

/// One commissioning-log entry as stored: `{seq, t_ms, param_set, kind, data}`.
#[derive(Debug, Clone, Serialize, ToSchema)]
pub struct LogEntry {
    /// Position in the session's log, from 1.
    pub seq: i64,
    /// Wall-clock time, ms since the Unix epoch.
    pub t_ms: i64,
    /// The controller parameter set in force (for an entry that installs
    /// one, e.g. `controller`: the one it created).
    pub param_set: i64,
    /// `kind` and its `data`.
    #[serde(flatten)]
    pub event: LogEvent,
}

impl LogEntry {
    fn from_row(
        seq: i64,
        t_ms: i64,
        kind: String,
        param_set: i64,
        data: &str,
    ) -> Result<Self, StoreError> {
        Ok(Self {
            seq,
            t_ms,
            param_set,
            event: LogEvent::from_stored(kind, serde_json::from_str(data)?),
        })
    }
}

const SESSION_COLS: &str =
    "id, name, scenario, param_set, wizard_step, speed, created_ms, updated_ms, revision";

/// [`SESSION_COLS`] with an empty text in place of the scenario (list views).
const SUMMARY_COLS: &str =
    "id, name, '', param_set, wizard_step, speed, created_ms, updated_ms, revision";

/// Retention of per-cycle rows (issue #17): a live run logs one
/// `cycle_metrics` entry per pass of its program, forever; only the newest
/// this many per session are kept (every other kind is kept in full).
/// The default of `--max-cycle-rows`.
pub const MAX_CYCLE_ROWS_PER_SESSION: i64 = 2000;

/// Compaction runs when a session's log reaches a multiple of this many
/// entries (so it costs one indexed DELETE per 64 appends); more often
/// when fewer rows are kept.
const COMPACT_EVERY: i64 = 64;

fn session_from_row(row: &Row<'_>) -> rusqlite::Result<(SessionRecord, String)> {
    let scenario_text: String = row.get(2)?;
    Ok((
        SessionRecord {
            id: row.get(0)?,
            name: row.get(1)?,
            scenario: SessionScenario::Unrecognised(Value::Null),
            param_set: row.get(3)?,
            wizard_step: row.get(4)?,
            speed: row.get(5)?,
            created_ms: row.get(6)?,
            updated_ms: row.get(7)?,
            revision: row.get(8)?,
        },
        scenario_text,
    ))
}

fn finish(pair: (SessionRecord, String)) -> Result<SessionRecord, StoreError> {
    let (mut rec, text) = pair;
    rec.scenario = SessionScenario::from_value(serde_json::from_str(&text)?);
    Ok(rec)
}

/// Read one session inside a transaction.
pub fn load(tx: &Transaction<'_>, id: &str) -> Result<Option<SessionRecord>, StoreError> {
    let sql = format!("SELECT {SESSION_COLS} FROM sessions WHERE id = ?1");
    let pair = tx
        .query_row(&sql, params![id], session_from_row)
        .optional()?;
    pair.map(finish).transpose()
}

fn write(tx: &Transaction<'_>, rec: &SessionRecord) -> Result<(), StoreError> {
    tx.execute(
        "UPDATE sessions SET name = ?2, scenario = ?3, param_set = ?4, wizard_step = ?5,
         speed = ?6, updated_ms = ?7, revision = ?8 WHERE id = ?1",
        params![
            rec.id,
            rec.name,
            serde_json::to_string(&rec.scenario)?,
            rec.param_set,
            rec.wizard_step,
            rec.speed,
            rec.updated_ms,
            rec.revision
        ],
    )?;
    Ok(())
}

/// Append entries; a parameter-change entry moves `param_set` to its seq.
/// Only the log is touched: the session row (and its scenario) is neither
/// read nor parsed, so an append costs the same whatever the scenario weighs.
pub fn append(
    tx: &Transaction<'_>,
    id: &str,
    param_set: &mut i64,
    entries: &[LogEvent],
    keep_cycles: i64,
) -> Result<(), StoreError> {
    let mut seq: i64 = tx.query_row(
        "SELECT COALESCE(MAX(seq), 0) FROM log WHERE session_id = ?1",
        params![id],
        |r| r.get(0),
    )?;
    let t = now_ms();
    let every = COMPACT_EVERY.min(keep_cycles).max(1);
    for e in entries {
        seq += 1;
        if e.starts_param_set() {
            *param_set = seq;
        }
        tx.execute(
            "INSERT INTO log (session_id, seq, t_ms, kind, param_set, data)
             VALUES (?1, ?2, ?3, ?4, ?5, ?6)",
            params![id, seq, t, e.kind_name(), *param_set, e.data()?.to_string()],
        )?;
        if e.kind() == Some(LogKind::CycleMetrics) && seq % every == 0 {
            compact_cycles(tx, id, keep_cycles)?;
        }
    }
    Ok(())
}

/// Does the session exist? (Reads the key only.)
fn exists(tx: &Transaction<'_>, id: &str) -> Result<bool, StoreError> {
    let found = tx
        .query_row("SELECT 1 FROM sessions WHERE id = ?1", params![id], |_| {
            Ok(())
        })
        .optional()?;
    Ok(found.is_some())
}

const CYCLE_KIND: &str = LogKind::CycleMetrics.as_str();

/// Drop all but the newest `keep` `cycle_metrics` rows of a session.
pub fn compact_cycles(tx: &Transaction<'_>, id: &str, keep: i64) -> Result<usize, StoreError> {
    let n = tx.execute(
        "DELETE FROM log WHERE session_id = ?1 AND kind = ?2 AND seq <= (
             SELECT seq FROM log WHERE session_id = ?1 AND kind = ?2
             ORDER BY seq DESC LIMIT 1 OFFSET ?3)",
        params![id, CYCLE_KIND, keep],
    )?;
    Ok(n)
}

/// How many log entries of `kind` were recorded under `param_set`.
pub fn count_log(
    tx: &Transaction<'_>,
    id: &str,
    kind: LogKind,
    param_set: i64,
) -> Result<i64, StoreError> {
    Ok(tx.query_row(
        "SELECT COUNT(*) FROM log WHERE session_id = ?1 AND kind = ?2 AND param_set = ?3",
        params![id, kind.as_str(), param_set],
        |r| r.get(0),
    )?)
}

/// Rows (seq, t_ms, kind, param_set, data) into a page: at most `limit`
/// entries, and no more once their stored JSON passes `max_bytes` (at
/// least one entry is kept); `next` names the last entry kept when more
/// rows were left.
fn collect_page(
    mut rows: rusqlite::Rows<'_>,
    limit: i64,
    max_bytes: usize,
) -> Result<LogPage, StoreError> {
    let (mut entries, mut bytes, mut next) = (Vec::new(), 0usize, None);
    while let Some(r) = rows.next()? {
        let data: String = r.get(4)?;
        let full = entries.len() as i64 >= limit
            || (!entries.is_empty() && bytes + data.len() > max_bytes);
        if full {
            next = entries.last().map(|e: &LogEntry| e.seq);
            break;
        }
        bytes += data.len();
        entries.push(LogEntry::from_row(
            r.get(0)?,
            r.get(1)?,
            r.get(2)?,
            r.get(3)?,
            &data,
        )?);
    }
    Ok(LogPage { entries, next })
}

/// What a [`Store::modify`] closure sees: the open transaction and the row.
pub type ModifyFn<T, E> =
    Box<dyn FnOnce(&Transaction<'_>, &mut SessionRecord) -> Result<(T, Vec<LogEvent>), E> + Send>;

impl Store {
    /// Insert a new session with its first log entry, unless `max` sessions exist.
    /// Returns `Ok(None)` when the limit is reached.
    pub async fn create_session(
        &self,
        mut rec: SessionRecord,
        first: LogEvent,
        max: usize,
    ) -> Result<Option<SessionRecord>, StoreError> {
        let keep = self.max_cycle_rows;
        self.call(move |conn| {
            let tx = conn.transaction()?;
            let n: i64 = tx.query_row("SELECT COUNT(*) FROM sessions", [], |r| r.get(0))?;
            if n as usize >= max {
                return Ok(None);
            }
            tx.execute(
                "INSERT INTO sessions (id, name, scenario, param_set, wizard_step, speed,
                 created_ms, updated_ms, revision) VALUES (?1, ?2, ?3, 0, ?4, ?5, ?6, ?6, 1)",
                params![
                    rec.id,
                    rec.name,
                    serde_json::to_string(&rec.scenario)?,
                    rec.wizard_step,
                    rec.speed,
                    rec.created_ms
                ],
            )?;
            append(&tx, &rec.id, &mut rec.param_set, &[first], keep)?;
            write(&tx, &rec)?;
            tx.commit()?;
            Ok(Some(rec))
        })
        .await
    }

    pub async fn get_session(&self, id: String) -> Result<Option<SessionRecord>, StoreError> {
        self.call(move |conn| {
            let tx = conn.transaction()?;
            load(&tx, &id)
        })
        .await
    }

    /// One page of sessions, oldest first, *without* their scenario
    /// documents (`scenario` is `null`): the list view never reads them, so
    /// its cost does not grow with the size of the stored scenarios.
    pub async fn list_sessions(
        &self,
        limit: i64,
        offset: i64,
    ) -> Result<Vec<SessionRecord>, StoreError> {
        self.call(move |conn| {
            let sql = format!(
                "SELECT {SUMMARY_COLS} FROM sessions ORDER BY created_ms, id LIMIT ?1 OFFSET ?2"
            );
            let mut stmt = conn.prepare(&sql)?;
            let rows = stmt.query_map(params![limit, offset], session_from_row)?;
            rows.map(|r| Ok(r?.0)).collect()
        })
        .await
    }

    pub async fn delete_session(&self, id: String) -> Result<bool, StoreError> {
        self.call(move |conn| {
            let tx = conn.transaction()?;
            tx.execute("DELETE FROM log WHERE session_id = ?1", params![id])?;
            let n = tx.execute("DELETE FROM sessions WHERE id = ?1", params![id])?;
            tx.commit()?;
            Ok(n > 0)
        })
        .await
    }

    /// Atomic read-modify-write of one session: `f` changes the record and
    /// returns log entries; both are committed together, or nothing is if
    /// `f` fails. `Ok(None)`: no such session.
    pub async fn modify<T, E>(
        &self,
        id: String,
        f: ModifyFn<T, E>,
    ) -> Result<Option<Result<(SessionRecord, T), E>>, StoreError>
    where
        T: Send + 'static,
        E: Send + 'static,
    {
        let keep = self.max_cycle_rows;
        self.call(move |conn| {
            let tx = conn.transaction()?;
            let Some(mut rec) = load(&tx, &id)? else {
                return Ok(None);
            };
            let before = rec.clone();
            let (out, entries) = match f(&tx, &mut rec) {
                Ok(v) => v,
                Err(e) => return Ok(Some(Err(e))),
            };
            // Nothing changed and nothing to log (e.g. `PATCH {}`): no new
            // revision, no write (issue #17 item 11).
            if entries.is_empty() && rec == before {
                return Ok(Some(Ok((rec, out))));
            }
            append(&tx, &rec.id, &mut rec.param_set, &entries, keep)?;
            rec.updated_ms = now_ms();
            rec.revision += 1;
            write(&tx, &rec)?;
            tx.commit()?;
            Ok(Some(Ok((rec, out))))
        })
        .await
    }

    /// Append entries without changing anything else (live per-cycle metrics).
    /// Entries are tagged with `param_set` (the set that produced them).
    /// Returns false if the session no longer exists.
    pub async fn append_log(
        &self,
        id: String,
        param_set: i64,
        entries: Vec<LogEvent>,
    ) -> Result<bool, StoreError> {
        let keep = self.max_cycle_rows;
        self.call(move |conn| {
            let tx = conn.transaction()?;
            if !exists(&tx, &id)? {
                return Ok(false);
            }
            append(&tx, &id, &mut { param_set }, &entries, keep)?;
            tx.commit()?;
            Ok(true)
        })
        .await
    }

    /// Like [`Store::append_log`] without waiting (from a live thread).
    pub fn submit_log(&self, id: String, param_set: i64, entries: Vec<LogEvent>) {
        let keep = self.max_cycle_rows;
        self.submit(move |conn| {
            let tx = conn.transaction()?;
            if exists(&tx, &id)? {
                append(&tx, &id, &mut { param_set }, &entries, keep)?;
            }
            tx.commit()?;
            Ok(())
        });
    }

    /// Like [`Store::read_log`] for kinds in `kinds` (all when empty), but
    /// stops once the entries' stored JSON exceeds `max_bytes` (at least
    /// one entry is returned) and says where the next page starts: memory
    /// per request is bounded whatever the stored entries weigh.
    pub async fn read_log_page(
        &self,
        id: String,
        (after, before): (i64, Option<i64>),
        limit: i64,
        kinds: Vec<String>,
        order: LogOrder,
        max_bytes: usize,
    ) -> Result<LogPage, StoreError> {
        self.call(move |conn| {
            let kinds_json = serde_json::to_string(&kinds)?;
            let sql = format!(
                "SELECT seq, t_ms, kind, param_set, data FROM log
                 WHERE session_id = ?1 AND seq > ?2 AND (?5 IS NULL OR seq < ?5)
                   AND (?3 = '[]' OR kind IN (SELECT value FROM json_each(?3)))
                 ORDER BY seq {} LIMIT ?4",
                match order {
                    LogOrder::OldestFirst => "ASC",
                    LogOrder::NewestFirst => "DESC",
                }
            );
            let mut stmt = conn.prepare(&sql)?;
            let rows = stmt.query(params![id, after, kinds_json, limit + 1, before])?;
            collect_page(rows, limit, max_bytes)
        })
        .await
    }

    /// The newest entries except those of kind `except` (the sheet leaves
    /// out `cycle_metrics`), within `limit` and the `max_bytes` budget of
    /// [`Store::read_log_page`], newest first; `next` is set if older ones
    /// were left out.
    pub async fn read_recent_log_except(
        &self,
        id: String,
        except: LogKind,
        limit: i64,
        max_bytes: usize,
    ) -> Result<LogPage, StoreError> {
        self.call(move |conn| {
            let mut stmt = conn.prepare(
                "SELECT seq, t_ms, kind, param_set, data FROM log
                 WHERE session_id = ?1 AND kind <> ?2 ORDER BY seq DESC LIMIT ?3",
            )?;
            let rows = stmt.query(params![id, except.as_str(), limit + 1])?;
            collect_page(rows, limit, max_bytes)
        })
        .await
    }

    /// Log entries with `seq > after`, at most `limit`: the oldest first,
    /// or with `order` [`LogOrder::NewestFirst`] the newest (e.g. the latest
    /// robustness check without reading every earlier one).
    pub async fn read_log(
        &self,
        id: String,
        after: i64,
        limit: i64,
        kind: Option<LogKind>,
        order: LogOrder,
    ) -> Result<Vec<LogEntry>, StoreError> {
        self.call(move |conn| {
            let sql = format!(
                "SELECT seq, t_ms, kind, param_set, data FROM log
                 WHERE session_id = ?1 AND seq > ?2 AND (?3 IS NULL OR kind = ?3)
                 ORDER BY seq {} LIMIT ?4",
                match order {
                    LogOrder::OldestFirst => "ASC",
                    LogOrder::NewestFirst => "DESC",
                }
            );
            let mut stmt = conn.prepare(&sql)?;
            let kind = kind.map(LogKind::as_str);
            let rows = stmt.query_map(params![id, after, kind, limit], |r| {
                let data: String = r.get(4)?;
                Ok((r.get(0)?, r.get(1)?, r.get(2)?, r.get(3)?, data))
            })?;
            rows.map(|r| {
                let (seq, t_ms, kind, param_set, data): (i64, i64, String, i64, String) = r?;
                LogEntry::from_row(seq, t_ms, kind, param_set, &data)
            })
            .collect()
        })
        .await
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::log::{
        ChangeSource, ControllerChanged, ControllerSet, CycleMetrics, Renamed, ScenarioChanged,
    };
    use serde_json::json;

    fn a_controller() -> ControllerConfig {
        serde_json::from_value(json!({"kind": "sta", "c_bar": 2.0})).unwrap()
    }

    fn created() -> LogEvent {
        LogEvent::Created(ControllerSet {
            controller: a_controller(),
        })
    }

    fn cycle(n: u64) -> LogEvent {
        LogEvent::CycleMetrics(CycleMetrics {
            cycle: n,
            metrics: crate::log::fixtures::metrics(),
        })
    }

    fn cycle_of(e: &LogEntry) -> Option<u64> {
        match &e.event {
            LogEvent::CycleMetrics(c) => Some(c.cycle),
            _ => None,
        }
    }

    fn record(id: &str) -> SessionRecord {
        SessionRecord {
            id: id.into(),
            name: "axis".into(),
            scenario: SessionScenario::from_value(json!({"controller": {"kind": "msta"}})),
            param_set: 0,
            wizard_step: "setup".into(),
            speed: 1.0,
            created_ms: 1,
            updated_ms: 1,
            revision: 1,
        }
    }

    #[tokio::test]
    async fn per_cycle_rows_are_compacted_and_other_kinds_kept() {
        let store = Store::open_in_memory().unwrap();
        let first = created();
        store.create_session(record("a"), first, 10).await.unwrap();
        let total = MAX_CYCLE_ROWS_PER_SESSION + 3 * COMPACT_EVERY;
        for batch in 0..total / 100 + 1 {
            let entries = (0..100).map(|i| cycle((batch * 100 + i) as u64)).collect();
            store.append_log("a".into(), 1, entries).await.unwrap();
        }
        let page = store
            .read_log_page(
                "a".into(),
                (0, None),
                10_000,
                vec![],
                LogOrder::OldestFirst,
                usize::MAX,
            )
            .await
            .unwrap();
        let cycles = page
            .entries
            .iter()
            .filter(|e| e.event.kind() == Some(LogKind::CycleMetrics))
            .count() as i64;
        assert!(
            (MAX_CYCLE_ROWS_PER_SESSION..MAX_CYCLE_ROWS_PER_SESSION + COMPACT_EVERY)
                .contains(&cycles),
            "{cycles} cycle rows kept"
        );
        assert_eq!(
            page.entries[0].event.kind(),
            Some(LogKind::Created),
            "other kinds are never compacted"
        );
        let last = page.entries.last().unwrap();
        assert_eq!(
            cycle_of(last),
            Some(((total / 100) * 100 + 99) as u64),
            "the newest are kept"
        );
    }

    async fn cycle_rows(store: &Store, id: &str) -> usize {
        let page = store
            .read_log_page(
                id.into(),
                (0, None),
                100_000,
                vec!["cycle_metrics".into()],
                LogOrder::OldestFirst,
                usize::MAX,
            )
            .await
            .unwrap();
        page.entries.len()
    }

    /// `--max-cycle-rows` (issue #17 item 11: the cap was a constant).
    #[tokio::test]
    async fn the_cycle_row_cap_is_configurable() {
        let store = Store::open_in_memory().unwrap().with_max_cycle_rows(10);
        let first = created();
        store.create_session(record("a"), first, 10).await.unwrap();
        for i in 0..100 {
            let e = cycle(i);
            store.append_log("a".into(), 1, vec![e]).await.unwrap();
        }
        let kept = cycle_rows(&store, "a").await;
        assert!((10..20).contains(&kept), "{kept} rows kept for a cap of 10");
    }

    /// Issue #17: an append read and parsed the whole session (its scenario
    /// can be megabytes) only to learn that it exists. Now it reads the key:
    /// it works even when the stored scenario could not be parsed at all.
    #[tokio::test]
    async fn an_append_does_not_read_the_scenario() {
        let store = Store::open_in_memory().unwrap();
        let first = created();
        store.create_session(record("a"), first, 10).await.unwrap();
        store
            .call(|conn| {
                conn.execute(
                    "UPDATE sessions SET scenario = 'not JSON' WHERE id = 'a'",
                    [],
                )?;
                Ok(())
            })
            .await
            .unwrap();
        let e = cycle(1);
        assert!(store.append_log("a".into(), 1, vec![e]).await.unwrap());
        let e = cycle(2);
        store.submit_log("a".into(), 1, vec![e]);
        assert_eq!(cycle_rows(&store, "a").await, 2);
        let e = cycle(3);
        assert!(!store.append_log("gone".into(), 1, vec![e]).await.unwrap());
    }

    /// Issue #17 item 11: a change that changes nothing (`PATCH {}`) keeps
    /// the revision and adds no log entry.
    #[tokio::test]
    async fn a_modify_that_changes_nothing_keeps_the_revision() {
        let store = Store::open_in_memory().unwrap();
        let first = created();
        let created = store
            .create_session(record("a"), first, 10)
            .await
            .unwrap()
            .unwrap();
        let nothing: ModifyFn<(), StoreError> = Box::new(|_, _| Ok(((), vec![])));
        let (rec, ()) = store
            .modify("a".into(), nothing)
            .await
            .unwrap()
            .unwrap()
            .unwrap();
        assert_eq!(rec.revision, created.revision);
        let stored = store.get_session("a".into()).await.unwrap().unwrap();
        assert_eq!(stored.revision, created.revision);
        let rename: ModifyFn<(), StoreError> = Box::new(|_, rec| {
            rec.name = "new".into();
            let e = LogEvent::Rename(Renamed {
                from: "axis".into(),
                to: "new".into(),
            });
            Ok(((), vec![e]))
        });
        let (rec, ()) = store
            .modify("a".into(), rename)
            .await
            .unwrap()
            .unwrap()
            .unwrap();
        assert_eq!(rec.revision, created.revision + 1);
    }

    /// Rows as an earlier server wrote them (raw SQL, before the log had a
    /// type): each reads as its kind, and a kind no version of this server
    /// wrote reads back as stored instead of failing the page.
    #[tokio::test]
    async fn rows_written_before_the_log_type_existed_still_read() {
        let store = Store::open_in_memory().unwrap();
        store
            .create_session(record("a"), created(), 10)
            .await
            .unwrap();
        store
            .call(|conn| {
                // Metrics as the server logged them before issue #14.
                let m = crate::log::fixtures::METRICS_BEFORE_ISSUE_14;
                let c = crate::log::fixtures::msta();
                let (pi, design) = crate::log::fixtures::pi_benchmark();
                let verify = format!(
                    r#"{{"controller":{{"config":{c},"metrics":{m}}},"pi_benchmark":{{"config":{pi},"design":{design},"metrics":{m}}},"ratio_to_pi":{{"max_error":null,"rms_error":0.5}}}}"#
                );
                let cycle = format!(r#"{{"cycle":4,"metrics":{m}}}"#);
                // An evaluation logged the section as the user sent it.
                let sent = r#"{"kind":"msta","gamma_bar":4,"delta":8}"#;
                let evaluation = format!(r#"{{"controller":{sent},"metrics":{m}}}"#);
                let unknown = format!(r#"{{"controller":{{"kind":"pid","kp":1}},"metrics":{m}}}"#);
                conn.execute_batch(
                    r#"INSERT INTO log (session_id, seq, t_ms, kind, param_set, data) VALUES
                    ('a', 2, 5, 'wizard', 1, '{"from":"setup","to":"step1"}'),
                    ('a', 4, 7, 'annotation', 1, '{"text":"from a newer server"}'),
                    ('a', 5, 8, 'speed', 1, '"not an object"');"#,
                )?;
                conn.execute(
                    "INSERT INTO log (session_id, seq, t_ms, kind, param_set, data) VALUES
                     ('a', 3, 6, 'verify', 1, ?1), ('a', 6, 9, 'cycle_metrics', 1, ?2),
                     ('a', 7, 10, 'evaluation', 1, ?3), ('a', 8, 11, 'evaluation', 1, ?4)",
                    params![verify, cycle, evaluation, unknown],
                )?;
                Ok(())
            })
            .await
            .unwrap();
        let page = store
            .read_log_page(
                "a".into(),
                (1, None),
                100,
                vec![],
                LogOrder::OldestFirst,
                usize::MAX,
            )
            .await
            .unwrap();
        let e = &page.entries;
        assert!(matches!(&e[0].event, LogEvent::Wizard(w) if w.to == "step1"));
        assert!(
            matches!(&e[1].event, LogEvent::Verify(v) if v.ratio_to_pi.rms_error == Some(0.5)
            && v.pi_benchmark.metrics.rms_error_m == 1e-4)
        );
        assert!(
            matches!(&e[4].event, LogEvent::CycleMetrics(c) if c.cycle == 4
            && c.metrics == crate::log::fixtures::metrics())
        );
        assert_eq!(
            (e[2].event.kind(), e[2].event.kind_name()),
            (None, "annotation")
        );
        assert_eq!((e[3].event.kind(), e[3].event.kind_name()), (None, "speed"));
        let wire = serde_json::to_value(e).unwrap();
        assert_eq!(wire[2]["data"], json!({"text": "from a newer server"}));
        assert_eq!(wire[3]["data"], json!("not an object"));
        assert_eq!(wire[1]["data"]["ratio_to_pi"]["max_error"], json!(null));
        // The section as sent reads as the controller that ran (defaults
        // filled in); a kind this server does not have stays as stored.
        assert!(
            matches!(&e[5].event, LogEvent::Evaluation(v) if v.controller.kind() == "msta"
            && v.metrics.samples == 11000),
            "{:?}",
            e[5].event
        );
        assert_eq!(wire[5]["data"]["controller"]["error_unit_m"], json!(0.001));
        assert_eq!(
            (e[6].event.kind(), e[6].event.kind_name()),
            (None, "evaluation")
        );
        assert_eq!(
            wire[6]["data"]["controller"],
            json!({"kind": "pid", "kp": 1})
        );
    }

    #[tokio::test]
    async fn a_log_page_stops_at_its_byte_budget_and_names_the_next() {
        let store = Store::open_in_memory().unwrap();
        let first = created();
        store.create_session(record("a"), first, 10).await.unwrap();
        let big = "x".repeat(500);
        let doc = sim_core::presets::scenario_document("axis2_tc1").expect("preset");
        let raw = RawScenario::from_value(&doc).expect("a document");
        let entries = (0..10)
            .map(|i| {
                LogEvent::Scenario(Box::new(ScenarioChanged {
                    scenario: RawScenario {
                        schema: format!("{i}{big}"),
                        ..raw.clone()
                    },
                    source: ChangeSource::Rest,
                }))
            })
            .collect();
        store.append_log("a".into(), 1, entries).await.unwrap();
        let (mut seen, mut after, mut pages) = (vec![], 0, 0);
        loop {
            let p = store
                .read_log_page(
                    "a".into(),
                    (after, None),
                    100,
                    vec![],
                    LogOrder::OldestFirst,
                    2500,
                )
                .await
                .unwrap();
            assert!(p.entries.len() <= 3, "a page holds ≤ 2500 bytes of entries");
            seen.extend(p.entries.iter().map(|e| e.seq));
            pages += 1;
            match p.next {
                Some(n) => after = n,
                None => break,
            }
        }
        assert_eq!(seen, (1..=11).collect::<Vec<i64>>());
        assert!(pages >= 4, "{pages} pages");
        let only = store
            .read_log_page(
                "a".into(),
                (0, None),
                100,
                vec![LogKind::Created.as_str().into()],
                LogOrder::OldestFirst,
                10,
            )
            .await
            .unwrap();
        assert_eq!((only.entries.len(), only.next), (1, None));
    }

    #[tokio::test]
    async fn create_modify_log_and_delete() {
        let store = Store::open_in_memory().unwrap();
        let first = created();
        let rec = store.create_session(record("a"), first, 10).await.unwrap();
        assert_eq!(rec.unwrap().param_set, 1);
        let f: ModifyFn<(), ()> = Box::new(|_, rec| {
            rec.name = "renamed".into();
            Ok((
                (),
                vec![LogEvent::Controller(ControllerChanged {
                    controller: a_controller(),
                    source: ChangeSource::Rest,
                })],
            ))
        });
        let (rec, ()) = store.modify("a".into(), f).await.unwrap().unwrap().unwrap();
        assert_eq!(
            (rec.name.as_str(), rec.param_set, rec.revision),
            ("renamed", 2, 2)
        );
        let entries = vec![cycle(1)];
        assert!(store.append_log("a".into(), 2, entries).await.unwrap());
        let log = store
            .read_log("a".into(), 0, 100, None, LogOrder::OldestFirst)
            .await
            .unwrap();
        let kinds: Vec<_> = log
            .iter()
            .map(|e| (e.event.kind_name(), e.param_set))
            .collect();
        assert_eq!(
            kinds,
            [("created", 1), ("controller", 2), ("cycle_metrics", 2)]
        );
        assert!(store.delete_session("a".into()).await.unwrap());
        assert!(store.get_session("a".into()).await.unwrap().is_none());
    }

    #[tokio::test]
    async fn session_limit_and_failed_modify_leave_no_trace() {
        let store = Store::open_in_memory().unwrap();
        let mk = || created();
        assert!(
            store
                .create_session(record("a"), mk(), 1)
                .await
                .unwrap()
                .is_some()
        );
        assert!(
            store
                .create_session(record("b"), mk(), 1)
                .await
                .unwrap()
                .is_none()
        );
        let f: ModifyFn<(), &'static str> = Box::new(|_, rec| {
            rec.name = "lost".into();
            Err("refused")
        });
        let r = store.modify("a".into(), f).await.unwrap().unwrap();
        assert_eq!(r.unwrap_err(), "refused");
        let rec = store.get_session("a".into()).await.unwrap().unwrap();
        assert_eq!(rec.name, "axis");
    }
}
