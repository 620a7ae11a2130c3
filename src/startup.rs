//! Starting and stopping the service: bind, serve, and on SIGTERM or SIGINT stop accepting,
//! finish the requests in flight and return.

use crate::config::{Config, DEFAULT_REQUEST_TIMEOUT_MS, MAX_REQUEST_HEAD_BYTES, ServeArgs};
use crate::http::app;
use crate::telemetry;
use axum::Router;
use hyper_util::rt::{TokioIo, TokioTimer};
use hyper_util::server::graceful::GracefulShutdown;
use hyper_util::service::TowerToHyperService;
use std::future::Future;
use std::time::Duration;
use tokio::net::TcpListener;

/// Serves `router` on `listener` until `shutdown` completes, then lets the requests in
/// flight finish and returns. A client gets the default request timeout to send a request
/// head; see [`serve_with`].
pub async fn serve(
    listener: TcpListener,
    router: Router,
    shutdown: impl Future<Output = ()> + Send + 'static,
) -> std::io::Result<()> {
    let header_read_timeout = Duration::from_millis(DEFAULT_REQUEST_TIMEOUT_MS);
    serve_with(listener, router, shutdown, header_read_timeout).await
}

/// [`serve`], with the time a connection gets to send a whole request head (from its
/// opening, or from the end of the previous response) before it is closed. A head longer
/// than [`MAX_REQUEST_HEAD_BYTES`] is answered 431.
///
/// The request timeout only starts once the head has arrived, and `axum::serve` sets no
/// timer for hyper's header read timeout, so without this a client dribbling its head a
/// byte at a time (slowloris) would hold its connection for ever.
pub async fn serve_with(
    listener: TcpListener,
    router: Router,
    shutdown: impl Future<Output = ()> + Send + 'static,
    header_read_timeout: Duration,
) -> std::io::Result<()> {
    let mut builder = hyper::server::conn::http1::Builder::new();
    builder
        .timer(TokioTimer::new())
        .header_read_timeout(header_read_timeout)
        .max_header_size(MAX_REQUEST_HEAD_BYTES);
    let graceful = GracefulShutdown::new();
    let mut shutdown = std::pin::pin!(shutdown);
    loop {
        let accepted = tokio::select! {
            accepted = listener.accept() => accepted,
            () = &mut shutdown => break,
        };
        let stream = match accepted {
            Ok((stream, _)) => stream,
            Err(error) => {
                if !matches!(
                    error.kind(),
                    std::io::ErrorKind::ConnectionRefused
                        | std::io::ErrorKind::ConnectionAborted
                        | std::io::ErrorKind::ConnectionReset
                ) {
                    // Out of file descriptors, say: wait for some connections to close.
                    tracing::error!(%error, "cannot accept a connection");
                    tokio::time::sleep(Duration::from_secs(1)).await;
                }
                continue;
            }
        };
        // Responses are written whole; waiting to coalesce them only adds latency.
        if let Err(error) = stream.set_nodelay(true) {
            tracing::warn!(%error, "cannot set TCP_NODELAY");
        }
        let connection = builder.serve_connection(
            TokioIo::new(stream),
            TowerToHyperService::new(router.clone()),
        );
        let connection = graceful.watch(connection);
        tokio::spawn(async move {
            if let Err(error) = connection.await {
                tracing::debug!(%error, "connection ended with an error");
            }
        });
    }
    drop(listener);
    graceful.shutdown().await;
    Ok(())
}

/// Completes on SIGTERM or SIGINT (Ctrl-C).
pub async fn shutdown_signal() {
    let interrupt = async {
        if let Err(error) = tokio::signal::ctrl_c().await {
            tracing::error!(%error, "cannot listen for SIGINT");
            std::future::pending::<()>().await;
        }
    };
    #[cfg(unix)]
    let terminate = async {
        match tokio::signal::unix::signal(tokio::signal::unix::SignalKind::terminate()) {
            Ok(mut signal) => {
                signal.recv().await;
            }
            Err(error) => {
                tracing::error!(%error, "cannot listen for SIGTERM");
                std::future::pending::<()>().await;
            }
        }
    };
    #[cfg(not(unix))]
    let terminate = std::future::pending::<()>();
    tokio::select! {
        () = interrupt => tracing::info!("SIGINT: shutting down"),
        () = terminate => tracing::info!("SIGTERM: shutting down"),
    }
}

/// `mixlogic serve`: logs, binds `args.addr` and serves until a signal; the error says why
/// the service could not start or failed.
pub fn run(args: &ServeArgs) -> Result<(), String> {
    telemetry::init(args.log_format, &args.log_level)?;
    let runtime = tokio::runtime::Builder::new_multi_thread()
        .enable_all()
        .build()
        .map_err(|error| format!("cannot start the runtime: {error}"))?;
    runtime.block_on(async {
        let listener = TcpListener::bind(args.addr)
            .await
            .map_err(|error| format!("cannot listen on {}: {error}", args.addr))?;
        let config = Config::from(args);
        tracing::info!(
            addr = %args.addr,
            ?config,
            allocator_purge_delay_ms = crate::allocator::purge_delay_ms(),
            huge_pages_off = crate::allocator::huge_pages_disabled(),
            "listening"
        );
        serve_with(
            listener,
            app(&config),
            shutdown_signal(),
            config.request_timeout,
        )
        .await
        .map_err(|error| format!("server failed: {error}"))?;
        tracing::info!("stopped");
        Ok(())
    })
}
