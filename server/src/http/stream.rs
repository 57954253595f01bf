//! `GET /api/v1/sessions/{id}/stream`: the live WebSocket. Like axum's chat
//! example (STYLE 6): subscribe to the session's broadcast, forward frames,
//! read commands, and turn `Lagged(n)` into a gap marker for that viewer
//! only. The viewer logic is generic over `Sink`/`Stream` of text (STYLE 7).

use std::sync::Arc;
use std::time::Duration;

use axum::extract::State;
use axum::extract::ws::rejection::WebSocketUpgradeRejection;
use axum::extract::ws::{CloseFrame, Message, WebSocket, WebSocketUpgrade, close_code};
use axum::http::HeaderMap;
use axum::response::Response;
use futures_util::{Sink, SinkExt, Stream, StreamExt};
use tokio::sync::broadcast::error::RecvError;

use super::error::ApiError;
use super::extract::{ApiPath, websocket_upgrade};
use crate::live::messages::{COLUMNS, ClientMsg};
use crate::live::{
    Attached, LiveHandle, LiveState, RunEnd, ServerMsg, StatusSnapshot, StopReason, Telemetry,
    ViewerGuard,
};
use crate::sessions::{self, ChangeSource};
use crate::state::AppState;

/// Largest message a viewer may send, bytes; also the largest frame, so a
/// 16 MiB frame header is refused before its payload is buffered.
const MAX_CLIENT_MESSAGE: usize = 64 * 1024;

/// Socket buffers per viewer (tungstenite's 128 KiB defaults made ~132 KiB
/// a viewer; frames are a few KiB, commands smaller).
const READ_BUFFER: usize = 16 * 1024;
const WRITE_BUFFER: usize = 16 * 1024;

/// Open the live stream (starts the live simulation if idle).
#[utoipa::path(get, path = "/sessions/{id}/stream", tag = "live",
    description = "WebSocket upgrade. Message schema in docs/api.md.",
    params(("Upgrade" = String, Header, pattern = "^websocket$"),
           ("Connection" = String, Header, pattern = "^[Uu]pgrade$"),
           ("Sec-WebSocket-Version" = String, Header, pattern = "^13$"),
           ("Sec-WebSocket-Key" = String, Header, pattern = "^[A-Za-z0-9+/]{22}==$")),
    responses((status = 101, description = "switching to WebSocket"),
              (status = 400, body = super::error::ErrorBody, description = "not a valid WebSocket handshake"),
              (status = 404, body = super::error::ErrorBody),
              (status = 426, body = super::error::ErrorBody, description = "the connection cannot be upgraded"),
              (status = 429, body = super::error::ErrorBody, description = "--max-live runs all have viewers, or --max-viewers reached"),
              (status = 503, body = super::error::ErrorBody, description = "the server is shutting down")))]
pub async fn stream(
    ws: Result<WebSocketUpgrade, WebSocketUpgradeRejection>,
    headers: HeaderMap,
    State(state): State<AppState>,
    ApiPath(id): ApiPath<String>,
) -> Result<Response, ApiError> {
    let ws = websocket_upgrade(ws, &headers)?;
    // Counted as a viewer from here: a run without viewers gives up its slot
    // to another session, and `--max-viewers` holds without a race.
    let live = sessions::ensure_live(&state, &id).await?;
    Ok(ws
        .max_message_size(MAX_CLIENT_MESSAGE)
        .max_frame_size(MAX_CLIENT_MESSAGE)
        .read_buffer_size(READ_BUFFER)
        .write_buffer_size(WRITE_BUFFER)
        .on_upgrade(move |socket| on_socket(state, id, live, socket)))
}

async fn on_socket(state: AppState, id: String, live: Attached, socket: WebSocket) {
    let _open = OpenSocket::new(&state);
    let (sink, stream) = socket.split();
    let sink = sink.with(|o: Outgoing| async move { Ok::<_, axum::Error>(to_message(o)) });
    let stream = stream.filter_map(|m| async move {
        match m {
            Ok(Message::Text(t)) => Some(Incoming::Text(t.to_string())),
            Ok(Message::Close(_)) => Some(Incoming::Closed),
            Err(e) => Some(incoming_error(e)),
            Ok(_) => None,
        }
    });
    serve_viewer(state, id, live, Box::pin(sink), Box::pin(stream)).await;
}

fn to_message(o: Outgoing) -> Message {
    match o {
        Outgoing::Text(t) => Message::Text(t.as_ref().into()),
        Outgoing::Close(code, reason) => Message::Close(Some(CloseFrame {
            code,
            reason: reason.into(),
        })),
    }
}

/// A read error. A protocol violation is answered with the close code
/// RFC 6455 §7.4.1 names for it (issue #17 item 11): 1002 protocol error,
/// 1007 text that is not UTF-8, 1009 a frame or message over 64 KiB.
/// Anything else (a reset socket) just ends the viewer.
fn incoming_error(e: axum::Error) -> Incoming {
    let code = match e.into_inner().downcast_ref::<tungstenite::Error>() {
        Some(tungstenite::Error::Protocol(_)) => close_code::PROTOCOL,
        Some(tungstenite::Error::Utf8(_)) => close_code::INVALID,
        Some(tungstenite::Error::Capacity(_)) => close_code::SIZE,
        _ => return Incoming::Closed,
    };
    Incoming::Violation(code)
}

/// Counts an open socket in `AppState::sockets` while alive.
struct OpenSocket(Arc<tokio::sync::watch::Sender<usize>>);

impl OpenSocket {
    fn new(state: &AppState) -> Self {
        state.sockets.send_modify(|n| *n += 1);
        Self(state.sockets.clone())
    }
}

impl Drop for OpenSocket {
    fn drop(&mut self) {
        self.0.send_modify(|n| *n = n.saturating_sub(1));
    }
}

/// What a viewer's socket delivered.
pub enum Incoming {
    Text(String),
    /// The client closed (or the socket broke).
    Closed,
    /// The client broke the protocol; close with this code.
    Violation(u16),
}

/// What the server sends on a viewer's socket.
#[derive(Debug, Clone, PartialEq)]
pub enum Outgoing {
    Text(Arc<str>),
    /// A close frame: status code (RFC 6455 §7.4) and reason.
    Close(u16, &'static str),
}

/// How long a viewer waits for the client's answer to its close frame, so
/// the connection ends after the closing handshake, not in the middle of it.
const CLOSE_HANDSHAKE: Duration = Duration::from_secs(1);

/// How long a viewer waits at shutdown for its run's final status (the
/// runner stops within one frame period).
const FINAL_STATUS: Duration = Duration::from_secs(2);

/// One viewer: forward telemetry, apply commands, until either side ends;
/// when the server ends it, a close frame and the closing handshake.
pub async fn serve_viewer<Si, St>(
    state: AppState,
    id: String,
    live: Attached,
    mut sink: Si,
    mut stream: St,
) where
    Si: Sink<Outgoing> + Unpin + Send,
    St: Stream<Item = Incoming> + Unpin + Send,
{
    let close = {
        let mut viewer = Viewer::new(live);
        viewer.run(&state, &id, &mut sink, &mut stream).await
        // The viewer leaves the count here, before the client can see the
        // socket close: a client that reconnects finds the slot free.
    };
    if let Some((code, reason)) = close
        && sink.send(Outgoing::Close(code, reason)).await.is_ok()
    {
        let answered =
            async { while !matches!(stream.next().await, Some(Incoming::Closed) | None) {} };
        let _ = tokio::time::timeout(CLOSE_HANDSHAKE, answered).await;
    }
    let _ = sink.close().await;
}

/// What a viewer does next.
enum Flow {
    Continue,
    /// Close the socket with this code and reason.
    Close(u16, &'static str),
    /// The socket is gone.
    Gone,
}

/// A viewer attached to the current live run of its session.
struct Viewer {
    handle: LiveHandle,
    rx: tokio::sync::broadcast::Receiver<Arc<Telemetry>>,
    /// How the run ended, once this viewer has been told.
    told: Option<RunEnd>,
    _guard: ViewerGuard,
}

impl Viewer {
    /// Subscribe before `hello` reads the status: an end this viewer misses
    /// on the broadcast is in that status (the runner updates it first).
    fn new(live: Attached) -> Self {
        Self {
            rx: live.handle.subscribe(),
            _guard: live.guard,
            handle: live.handle,
            told: None,
        }
    }

    /// Serve until the stream ends; `Some` if the server closes it.
    async fn run<Si, St>(
        &mut self,
        state: &AppState,
        id: &str,
        sink: &mut Si,
        stream: &mut St,
    ) -> Option<(u16, &'static str)>
    where
        Si: Sink<Outgoing> + Unpin + Send,
        St: Stream<Item = Incoming> + Unpin + Send,
    {
        let mut flow = self.hello(state, id, sink).await;
        let mut shutdown = state.shutdown.clone();
        loop {
            match flow {
                Flow::Continue => {}
                Flow::Close(code, reason) => return Some((code, reason)),
                Flow::Gone => return None,
            }
            flow = tokio::select! {
                msg = self.rx.recv() => self.forward(state, id, msg, sink).await,
                incoming = stream.next() => match incoming {
                    Some(Incoming::Text(t)) => self.command(state, id, &t, sink).await,
                    Some(Incoming::Violation(code)) => Flow::Close(code, "protocol violation"),
                    Some(Incoming::Closed) | None => Flow::Gone,
                },
                // A dropped sender also means the server is going away.
                () = shutting_down(&mut shutdown) => self.at_shutdown(sink).await,
            };
        }
    }

    /// `hello` and the current status; a run that ended already is handled
    /// as if its final status had just arrived.
    async fn hello<Si: Sink<Outgoing> + Unpin>(
        &mut self,
        state: &AppState,
        id: &str,
        sink: &mut Si,
    ) -> Flow {
        let status = self.handle.status();
        let hello = ServerMsg::Hello {
            session_id: self.handle.session_id().to_string(),
            param_set: status.param_set,
            controller: self.handle.controller(),
            columns: COLUMNS,
            sample_rate_hz: self.handle.sample_rate_hz(),
            frame_rate_hz: self.handle.frame_rate_hz(),
            speed: status.speed,
        };
        if send_text(sink, &hello.to_text()).await.is_err()
            || send_text(sink, &status.to_msg().to_text()).await.is_err()
        {
            return Flow::Gone;
        }
        match status.end {
            Some(end) => self.after_end(state, id, end, sink).await,
            None => Flow::Continue,
        }
    }

    /// Forward one broadcast message (a gap marker for lost ones).
    async fn forward<Si: Sink<Outgoing> + Unpin>(
        &mut self,
        state: &AppState,
        id: &str,
        msg: Result<Arc<Telemetry>, RecvError>,
        sink: &mut Si,
    ) -> Flow {
        let t = match msg {
            Ok(t) if t.end.is_some() && self.told.is_some() => return Flow::Continue,
            Ok(t) => t,
            Err(RecvError::Lagged(n)) => return gap(sink, n).await,
            Err(RecvError::Closed) => return Flow::Gone,
        };
        if sink.send(Outgoing::Text(t.text.clone())).await.is_err() {
            return Flow::Gone;
        }
        match &t.end {
            Some(end) => self.after_end(state, id, end.clone(), sink).await,
            None => Flow::Continue,
        }
    }

    /// The viewer was told the run ended: follow a restart, close on
    /// shutdown or deletion, else stay (a later command can restart it).
    async fn after_end<Si: Sink<Outgoing> + Unpin>(
        &mut self,
        state: &AppState,
        id: &str,
        end: RunEnd,
        sink: &mut Si,
    ) -> Flow {
        self.told = Some(end.clone());
        match end.stop_reason() {
            Some(r) if r.restarts() => self.restart(state, id, sink).await,
            Some(StopReason::SessionDeleted) => {
                Flow::Close(close_code::NORMAL, StopReason::SessionDeleted.message())
            }
            Some(r) if r.ends_the_stream() => Flow::Close(close_code::AWAY, r.message()),
            _ => Flow::Continue,
        }
    }

    /// Shutdown: everything the run says up to its final status, that status
    /// (or, for a run that had ended before, a fresh one saying why the
    /// stream closes now), then close as "going away" (1001).
    async fn at_shutdown<Si: Sink<Outgoing> + Unpin>(&mut self, sink: &mut Si) -> Flow {
        let away = Flow::Close(close_code::AWAY, StopReason::ShuttingDown.message());
        if self.told.is_none() {
            // `stop_all` ran before the shutdown flag: the final status is coming.
            let until_final = async {
                while self.told.is_none() {
                    match self.rx.recv().await {
                        Ok(t) => {
                            if sink.send(Outgoing::Text(t.text.clone())).await.is_err() {
                                return Flow::Gone;
                            }
                            self.told = t.end.clone();
                        }
                        Err(RecvError::Lagged(n)) => {
                            if let Flow::Gone = gap(sink, n).await {
                                return Flow::Gone;
                            }
                        }
                        Err(RecvError::Closed) => break,
                    }
                }
                Flow::Continue
            };
            if let Ok(Flow::Gone) = tokio::time::timeout(FINAL_STATUS, until_final).await {
                return Flow::Gone;
            }
        }
        if self.told != Some(RunEnd::Stopped(StopReason::ShuttingDown)) {
            let bye = StatusSnapshot {
                state: LiveState::Stopped,
                end: Some(RunEnd::Stopped(StopReason::ShuttingDown)),
                ..self.handle.status()
            };
            if send_text(sink, &bye.to_msg().to_text()).await.is_err() {
                return Flow::Gone;
            }
        }
        away
    }

    async fn restart<Si: Sink<Outgoing> + Unpin>(
        &mut self,
        state: &AppState,
        id: &str,
        sink: &mut Si,
    ) -> Flow {
        match sessions::ensure_live(state, id).await {
            Ok(live) => {
                *self = Viewer::new(live);
                Box::pin(self.hello(state, id, sink)).await
            }
            Err(e) => send_error(sink, e.into()).await,
        }
    }

    /// Apply one client message.
    async fn command<Si: Sink<Outgoing> + Unpin>(
        &mut self,
        state: &AppState,
        id: &str,
        text: &str,
        sink: &mut Si,
    ) -> Flow {
        let parsed: Result<ClientMsg, ApiError> = super::extract::parse_json(text.as_bytes());
        let result = match parsed {
            Ok(ClientMsg::SetController { controller }) => {
                sessions::set_controller(state, id, controller, ChangeSource::Stream)
                    .await
                    .map(|_| ())
                    .map_err(ApiError::from)
            }
            Ok(ClientMsg::SetSpeed { speed }) => {
                let p = sessions::SessionPatch {
                    speed: Some(speed),
                    ..Default::default()
                };
                sessions::patch(state, id, p, ChangeSource::Stream)
                    .await
                    .map(|_| ())
                    .map_err(ApiError::from)
            }
            Ok(ClientMsg::Restart) => Ok(()),
            Err(e) => Err(e),
        };
        match result {
            Err(e) => send_error(sink, e).await,
            Ok(()) if !self.handle.is_live() => self.restart(state, id, sink).await,
            Ok(()) => Flow::Continue,
        }
    }
}

/// Resolves once the server shuts down (or its shutdown sender is gone).
async fn shutting_down(shutdown: &mut tokio::sync::watch::Receiver<bool>) {
    // The guard `wait_for` returns is not `Send`: drop it here.
    let _ = shutdown.wait_for(|s| *s).await.map(|_| ());
}

async fn send_text<Si: Sink<Outgoing> + Unpin>(sink: &mut Si, text: &str) -> Result<(), ()> {
    sink.send(Outgoing::Text(Arc::from(text)))
        .await
        .map_err(|_| ())
}

async fn gap<Si: Sink<Outgoing> + Unpin>(sink: &mut Si, missed: u64) -> Flow {
    match send_text(sink, &ServerMsg::Gap { missed }.to_text()).await {
        Ok(()) => Flow::Continue,
        Err(()) => Flow::Gone,
    }
}

async fn send_error<Si: Sink<Outgoing> + Unpin>(sink: &mut Si, e: ApiError) -> Flow {
    let msg = ServerMsg::Error {
        code: e.body.code,
        message: e.body.message,
        field: e.body.field,
    };
    match send_text(sink, &msg.to_text()).await {
        Ok(()) => Flow::Continue,
        Err(()) => Flow::Gone,
    }
}
