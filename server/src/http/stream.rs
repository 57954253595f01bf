//! `GET /api/v1/sessions/{id}/stream`: the live WebSocket. Like axum's chat
//! example (STYLE 6): subscribe to the session's broadcast, forward frames,
//! read commands, and turn `Lagged(n)` into a gap marker for that viewer
//! only. The viewer logic is generic over `Sink`/`Stream` of text (STYLE 7).

use std::sync::Arc;

use axum::extract::State;
use axum::extract::ws::rejection::WebSocketUpgradeRejection;
use axum::extract::ws::{Message, WebSocket, WebSocketUpgrade};
use axum::http::HeaderMap;
use axum::response::Response;
use futures_util::{Sink, SinkExt, Stream, StreamExt};
use tokio::sync::broadcast::error::RecvError;

use super::error::ApiError;
use super::extract::{ApiPath, websocket_upgrade};
use crate::live::messages::{COLUMNS, ClientMsg};
use crate::live::{LiveHandle, ServerMsg, ViewerGuard};
use crate::sessions::{self, Source};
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
              (status = 429, body = super::error::ErrorBody, description = "--max-live or --max-viewers reached")))]
pub async fn stream(
    ws: Result<WebSocketUpgrade, WebSocketUpgradeRejection>,
    headers: HeaderMap,
    State(state): State<AppState>,
    ApiPath(id): ApiPath<String>,
) -> Result<Response, ApiError> {
    let ws = websocket_upgrade(ws, &headers)?;
    let handle = sessions::ensure_live(&state, &id).await?;
    let max = state.config.limits.max_viewers;
    if handle.viewers() >= max {
        return Err(ApiError::too_busy(format!(
            "this session already has {max} viewers (--max-viewers)"
        )));
    }
    Ok(ws
        .max_message_size(MAX_CLIENT_MESSAGE)
        .max_frame_size(MAX_CLIENT_MESSAGE)
        .read_buffer_size(READ_BUFFER)
        .write_buffer_size(WRITE_BUFFER)
        .on_upgrade(move |socket| on_socket(state, id, handle, socket)))
}

async fn on_socket(state: AppState, id: String, handle: LiveHandle, socket: WebSocket) {
    let _open = OpenSocket::new(&state);
    let (sink, stream) = socket.split();
    let sink = sink
        .with(|t: Arc<str>| async move { Ok::<_, axum::Error>(Message::Text(t.as_ref().into())) });
    let stream = stream.filter_map(|m| async move {
        match m {
            Ok(Message::Text(t)) => Some(Incoming::Text(t.to_string())),
            Ok(Message::Close(_)) | Err(_) => Some(Incoming::Closed),
            Ok(_) => None,
        }
    });
    serve_viewer(state, id, handle, Box::pin(sink), Box::pin(stream)).await;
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
    Closed,
}

/// One viewer: forward telemetry, apply commands, until either side ends.
pub async fn serve_viewer<Si, St>(
    state: AppState,
    id: String,
    handle: LiveHandle,
    mut sink: Si,
    mut stream: St,
) where
    Si: Sink<Arc<str>> + Unpin + Send,
    St: Stream<Item = Incoming> + Unpin + Send,
{
    let mut viewer = Viewer::attach(&state, &id, handle).await;
    if viewer.hello(&mut sink).await.is_err() {
        return;
    }
    let mut shutdown = state.shutdown.clone();
    let mut shutting_down = false;
    loop {
        tokio::select! {
            msg = viewer.rx.recv() => {
                let text: Arc<str> = match msg {
                    Ok(t) => t,
                    Err(RecvError::Lagged(n)) => Arc::from(ServerMsg::Gap { missed: n }.to_text()),
                    Err(RecvError::Closed) => break,
                };
                if sink.send(text).await.is_err() {
                    break;
                }
                if !viewer.handle.is_live() && !viewer.after_end(&state, &id, &mut sink).await {
                    break;
                }
            }
            incoming = stream.next() => match incoming {
                Some(Incoming::Text(t)) => {
                    if !viewer.command(&state, &id, &t, &mut sink).await {
                        break;
                    }
                }
                Some(Incoming::Closed) | None => break,
            },
            // The live run's final `status` is on its way (shutdown stops every
            // run first); keep forwarding until it arrives, so the viewer learns why.
            _ = shutdown.changed(), if !shutting_down => {
                shutting_down = true;
                if !viewer.handle.is_live() {
                    break;
                }
            }
        }
    }
    let _ = sink.close().await;
}

/// A viewer attached to the current live run of its session.
struct Viewer {
    handle: LiveHandle,
    rx: tokio::sync::broadcast::Receiver<Arc<str>>,
    _guard: ViewerGuard,
}

impl Viewer {
    async fn attach(_state: &AppState, _id: &str, handle: LiveHandle) -> Self {
        Self {
            rx: handle.subscribe(),
            _guard: handle.viewer(),
            handle,
        }
    }

    async fn hello<Si: Sink<Arc<str>> + Unpin>(&self, sink: &mut Si) -> Result<(), ()> {
        let status = self.handle.status();
        let hello = ServerMsg::Hello {
            session_id: self.handle.session_id().to_string(),
            param_set: status.param_set,
            controller: self.handle.controller_json(),
            columns: COLUMNS,
            sample_rate_hz: self.handle.sample_rate_hz(),
            frame_rate_hz: self.handle.frame_rate_hz(),
            speed: status.speed,
        };
        sink.send(Arc::from(hello.to_text()))
            .await
            .map_err(|_| ())?;
        sink.send(Arc::from(status.to_msg().to_text()))
            .await
            .map_err(|_| ())
    }

    /// The live run ended: follow a restart, else stay (a later command can
    /// restart it). False: close the socket.
    async fn after_end<Si: Sink<Arc<str>> + Unpin>(
        &mut self,
        state: &AppState,
        id: &str,
        sink: &mut Si,
    ) -> bool {
        let msg = self.handle.status().message.unwrap_or_default();
        if msg.starts_with("server shutting down") || msg.starts_with("session deleted") {
            return false;
        }
        if msg.starts_with("restart") {
            return self.restart(state, id, sink).await;
        }
        true
    }

    async fn restart<Si: Sink<Arc<str>> + Unpin>(
        &mut self,
        state: &AppState,
        id: &str,
        sink: &mut Si,
    ) -> bool {
        match sessions::ensure_live(state, id).await {
            Ok(h) => {
                *self = Viewer::attach(state, id, h).await;
                self.hello(sink).await.is_ok()
            }
            Err(e) => send_error(sink, e).await,
        }
    }

    /// Apply one client message. False: close the socket.
    async fn command<Si: Sink<Arc<str>> + Unpin>(
        &mut self,
        state: &AppState,
        id: &str,
        text: &str,
        sink: &mut Si,
    ) -> bool {
        let parsed: Result<ClientMsg, ApiError> = super::extract::parse_json(text.as_bytes());
        let result = match parsed {
            Ok(ClientMsg::SetController { controller }) => {
                sessions::set_controller(state, id, controller, Source::Stream)
                    .await
                    .map(|_| ())
            }
            Ok(ClientMsg::SetSpeed { speed }) => {
                let p = sessions::SessionPatch {
                    speed: Some(speed),
                    ..Default::default()
                };
                sessions::patch(state, id, p, Source::Stream)
                    .await
                    .map(|_| ())
            }
            Ok(ClientMsg::Restart) => Ok(()),
            Err(e) => Err(e),
        };
        match result {
            Err(e) => send_error(sink, e).await,
            Ok(()) if !self.handle.is_live() => self.restart(state, id, sink).await,
            Ok(()) => true,
        }
    }
}

async fn send_error<Si: Sink<Arc<str>> + Unpin>(sink: &mut Si, e: ApiError) -> bool {
    let msg = ServerMsg::Error {
        code: e.body.code,
        message: e.body.message,
        field: e.body.field,
    };
    sink.send(Arc::from(msg.to_text())).await.is_ok()
}
