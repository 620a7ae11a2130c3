//! What the test suites share: the shipped fixtures, the real server on an ephemeral port
//! with a client, and the allocator of a plain problem.

use mixlogic::config::Config;
use mixlogic::http::app;
use mixlogic::startup::serve;
use std::net::SocketAddr;
use tokio::net::TcpListener;
use tokio::sync::oneshot;
use tokio::task::JoinHandle;

/// A running server and the means to stop it.
pub struct Server {
    pub addr: SocketAddr,
    pub client: reqwest::Client,
    stop: Option<oneshot::Sender<()>>,
    task: JoinHandle<std::io::Result<()>>,
}

impl Server {
    pub async fn start(config: Config) -> Self {
        let listener = TcpListener::bind("127.0.0.1:0").await.expect("bind");
        let addr = listener.local_addr().expect("address");
        let (stop, stopped) = oneshot::channel::<()>();
        let task = tokio::spawn(serve(listener, app(&config), async move {
            let _ = stopped.await;
        }));
        Self {
            addr,
            client: reqwest::Client::new(),
            stop: Some(stop),
            task,
        }
    }

    pub async fn default() -> Self {
        Self::start(Config::default()).await
    }

    pub fn url(&self, path: &str) -> String {
        format!("http://{}{path}", self.addr)
    }

    pub async fn post_json(&self, path: &str, body: impl Into<reqwest::Body>) -> reqwest::Response {
        self.client
            .post(self.url(path))
            .header("content-type", "application/json")
            .body(body)
            .send()
            .await
            .expect("request sent")
    }

    pub async fn get(&self, path: &str) -> reqwest::Response {
        self.client
            .get(self.url(path))
            .send()
            .await
            .expect("request sent")
    }

    /// The value of the integer metric `name`.
    pub async fn metric(&self, name: &str) -> u64 {
        let text = self.get("/metrics").await.text().await.expect("metrics");
        text.lines()
            .find_map(|line| line.strip_prefix(name)?.strip_prefix(' ')?.parse().ok())
            .unwrap_or_else(|| panic!("no metric {name} in\n{text}"))
    }

    /// Stops accepting, waits for the requests in flight and returns how serving ended.
    pub async fn shut_down(mut self) -> std::io::Result<()> {
        if let Some(stop) = self.stop.take() {
            let _ = stop.send(());
        }
        self.task.await.expect("server task")
    }
}

/// The names of the shipped examples (`fixtures/NAME.request.json`), sorted.
pub fn fixture_names() -> Vec<String> {
    let directory = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("fixtures");
    let mut names: Vec<String> = std::fs::read_dir(directory)
        .expect("fixtures/")
        .filter_map(|entry| {
            let name = entry.ok()?.file_name().into_string().ok()?;
            name.strip_suffix(".request.json").map(str::to_string)
        })
        .collect();
    names.sort();
    names
}

/// The bytes of `fixtures/NAME.request.json`.
pub fn fixture_bytes(name: &str) -> Vec<u8> {
    std::fs::read(
        std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("fixtures")
            .join(format!("{name}.request.json")),
    )
    .expect("fixture")
}

/// `fixtures/NAME.request.json` as JSON.
pub fn fixture(name: &str) -> serde_json::Value {
    serde_json::from_slice(&fixture_bytes(name)).expect("JSON")
}

/// POSTs `body` as JSON to `path` and reads the answer as JSON, with its status.
pub async fn post(
    server: &Server,
    path: &str,
    body: &serde_json::Value,
) -> (reqwest::StatusCode, serde_json::Value) {
    let response = server.post_json(path, body.to_string()).await;
    let status = response.status();
    let bytes = response.bytes().await.expect("body");
    let value = serde_json::from_slice(&bytes)
        .unwrap_or_else(|e| panic!("{e}: {}", String::from_utf8_lossy(&bytes)));
    (status, value)
}

/// POSTs `body` as JSON to `path`, which must answer 200, and reads the answer.
pub async fn ok(server: &Server, path: &str, body: &serde_json::Value) -> serde_json::Value {
    let (status, value) = post(server, path, body).await;
    assert_eq!(status, reqwest::StatusCode::OK, "{value}");
    value
}

/// The allocator of `effectiveness` with no failure, uniform weights and `options`.
pub fn allocator_with(
    effectiveness: mixlogic_core::effectiveness::Effectiveness,
    options: &mixlogic_core::allocation::AllocationOptions,
) -> mixlogic_core::allocation::Allocator {
    let failures = mixlogic_core::allocation::failures::Failures::none(&effectiveness);
    let weights = mixlogic_core::allocation::weights::Weights::uniform(&effectiveness);
    mixlogic_core::allocation::Allocator::new(effectiveness, &failures, &weights, options)
        .expect("full rank")
}

/// The pointers of a problem document's `errors`, in order.
pub fn pointers(problem: &serde_json::Value) -> Vec<&str> {
    problem["errors"]
        .as_array()
        .expect("errors")
        .iter()
        .map(|fault| fault["pointer"].as_str().expect("pointer"))
        .collect()
}
