//! `relais align DIR`: the thesis's semi-automatic initialisation (§2.6) as a local web
//! page. The user aligns the model's wireframe on a frame (dragging it, or clicking model
//! vertices and their image positions), refines the pose automatically, and saves it as
//! the recording's `init.json`.
//!
//! [`Session`] holds what the page works on; [`handle`] answers one request (method,
//! path, body) without a socket, so the API is tested as a function; [`serve`] runs it
//! behind a [`tiny_http`] server bound to 127.0.0.1 only.
//!
//! HTTP API (JSON bodies; poses map world to camera, X_c = R X_w + t, R as rows):
//! - `GET /` the page; `GET /api/frame` the frame (PNG, grey); `GET /api/model` the
//!   camera, the model's vertices and edges, and the starting pose;
//! - `POST /api/solve` `{"points2d": [[u, v], ...], "points3d": [[x, y, z], ...]}` (and
//!   optionally `"init"`, `"ransac_px"`) → `relais pose solve`'s answer, or 422 with why;
//! - `POST /api/refine` `{"R", "t"}` → the automatic pose from that start, or 422 with why;
//! - `POST /api/save` `{"R", "t"}` → writes `DIR/init.json`, answers its path.

mod api;
mod session;

pub use session::{pose_json, Session, StartPose};

use std::io::Read;

/// The largest request body read, bytes: a thousand clicks are 60 KB of JSON.
pub const MAX_BODY_BYTES: usize = 1 << 20;

/// An HTTP answer: status, content type and body.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Reply {
    /// HTTP status code.
    pub status: u16,
    /// `Content-Type`.
    pub content_type: &'static str,
    /// The body.
    pub body: Vec<u8>,
}

impl Reply {
    fn json(status: u16, value: &serde_json::Value) -> Reply {
        Reply {
            status,
            content_type: "application/json",
            body: value.to_string().into_bytes(),
        }
    }

    /// A JSON error `{"error": message}`.
    fn error(status: u16, message: impl Into<String>) -> Reply {
        Reply::json(status, &serde_json::json!({ "error": message.into() }))
    }
}

/// The page, served from the binary (plain HTML, JavaScript and canvas; no build step).
const PAGE: &str = include_str!("page.html");

/// Answers one request. `path` may carry a query string (ignored); `body` is the request's
/// body (at most [`MAX_BODY_BYTES`]: the server refuses longer ones before this).
/// `/api/save` writes the session's `init.json`; nothing else changes a file.
pub fn handle(session: &Session, method: &str, path: &str, body: &[u8]) -> Reply {
    let path = path.split('?').next().unwrap_or("");
    match (method, path) {
        ("GET" | "HEAD", "/" | "/index.html") => Reply {
            status: 200,
            content_type: "text/html; charset=utf-8",
            body: PAGE.as_bytes().to_vec(),
        },
        ("GET" | "HEAD", "/api/frame") => Reply {
            status: 200,
            content_type: "image/png",
            body: session.frame_png().to_vec(),
        },
        ("GET" | "HEAD", "/api/model") => Reply::json(200, &session.model_json()),
        ("POST", "/api/solve") => api::with_json(body, |v| api::solve(session, v)),
        ("POST", "/api/refine") => api::with_json(body, |v| api::refine(session, v)),
        ("POST", "/api/save") => api::with_json(body, |v| api::save(session, v)),
        (_, "/" | "/index.html" | "/api/frame" | "/api/model") => {
            Reply::error(405, format!("{method} {path}: use GET"))
        }
        (_, "/api/solve" | "/api/refine" | "/api/save") => {
            Reply::error(405, format!("{method} {path}: use POST"))
        }
        _ => Reply::error(404, format!("{path}: no such page or API")),
    }
}

/// Binds the page's server to 127.0.0.1:`port` (0: a free port chosen by the system).
///
/// # Errors
/// Why the port cannot be bound.
pub fn bind(port: u16) -> Result<(tiny_http::Server, std::net::SocketAddr), String> {
    let server = tiny_http::Server::http(("127.0.0.1", port))
        .map_err(|e| format!("cannot listen on 127.0.0.1:{port}: {e}"))?;
    let addr = server
        .server_addr()
        .to_ip()
        .ok_or("the server is not on an IP address")?;
    Ok((server, addr))
}

/// Serves requests until the server is unblocked or fails; a bad request gets its 4xx and
/// the server goes on.
pub fn serve(server: &tiny_http::Server, session: &Session) {
    for mut request in server.incoming_requests() {
        let reply = match read_body(&mut request) {
            Ok(body) => handle(
                session,
                request.method().as_str(),
                request.url(),
                body.as_slice(),
            ),
            Err(reply) => reply,
        };
        let mut response =
            tiny_http::Response::from_data(reply.body).with_status_code(reply.status);
        if let Ok(h) = tiny_http::Header::from_bytes("Content-Type", reply.content_type) {
            response.add_header(h);
        }
        // A client that went away is not the server's failure.
        let _ = request.respond(response);
    }
}

/// The request's body, or the 413 when it is longer than [`MAX_BODY_BYTES`].
fn read_body(request: &mut tiny_http::Request) -> Result<Vec<u8>, Reply> {
    let too_long = || {
        Reply::error(
            413,
            format!("request body longer than {MAX_BODY_BYTES} bytes"),
        )
    };
    if request.body_length().is_some_and(|n| n > MAX_BODY_BYTES) {
        return Err(too_long());
    }
    let mut body = Vec::new();
    request
        .as_reader()
        .take(MAX_BODY_BYTES as u64 + 1)
        .read_to_end(&mut body)
        .map_err(|e| Reply::error(400, format!("cannot read the request body: {e}")))?;
    if body.len() > MAX_BODY_BYTES {
        return Err(too_long());
    }
    Ok(body)
}
