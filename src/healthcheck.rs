//! `mixlogic healthcheck`: asks a running service whether it is alive, for container
//! HEALTHCHECKs in images that have no curl.

use std::io::{Read, Write};
use std::net::{SocketAddr, TcpStream, ToSocketAddrs};
use std::time::Duration;

/// How long the check waits to connect, and then for the answer.
pub const HEALTHCHECK_TIMEOUT: Duration = Duration::from_secs(2);

/// Sends `GET /healthz` to the service listening on `addr` and returns `Ok` when it answers
/// 200. A service bound to the unspecified address (`0.0.0.0:8080`) is reached on loopback.
pub fn check(addr: &str) -> Result<(), String> {
    let target = resolve(addr)?;
    let mut stream = TcpStream::connect_timeout(&target, HEALTHCHECK_TIMEOUT)
        .map_err(|error| format!("cannot connect to {target}: {error}"))?;
    stream
        .set_read_timeout(Some(HEALTHCHECK_TIMEOUT))
        .and_then(|()| stream.set_write_timeout(Some(HEALTHCHECK_TIMEOUT)))
        .map_err(|error| format!("cannot set timeouts: {error}"))?;
    let request = format!("GET /healthz HTTP/1.1\r\nHost: {target}\r\nConnection: close\r\n\r\n");
    stream
        .write_all(request.as_bytes())
        .map_err(|error| format!("cannot send the request: {error}"))?;
    let mut head = [0u8; 64];
    let read = stream
        .read(&mut head)
        .map_err(|error| format!("no answer: {error}"))?;
    let status_line = String::from_utf8_lossy(&head[..read]);
    let status = status_line.split_whitespace().nth(1).unwrap_or("");
    if status == "200" {
        Ok(())
    } else {
        Err(format!(
            "/healthz answered {:?}",
            status_line.lines().next().unwrap_or("")
        ))
    }
}

fn resolve(addr: &str) -> Result<SocketAddr, String> {
    let mut target = addr
        .to_socket_addrs()
        .map_err(|error| format!("bad address {addr}: {error}"))?
        .next()
        .ok_or_else(|| format!("{addr} resolves to nothing"))?;
    if target.ip().is_unspecified() {
        target.set_ip(if target.is_ipv4() {
            std::net::Ipv4Addr::LOCALHOST.into()
        } else {
            std::net::Ipv6Addr::LOCALHOST.into()
        });
    }
    Ok(target)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_unspecified_address_is_checked_on_loopback() {
        assert_eq!(
            resolve("0.0.0.0:8080").unwrap().to_string(),
            "127.0.0.1:8080"
        );
        assert_eq!(resolve("[::]:9000").unwrap().to_string(), "[::1]:9000");
    }

    #[test]
    fn a_closed_port_fails() {
        let listener = std::net::TcpListener::bind("127.0.0.1:0").unwrap();
        let addr = listener.local_addr().unwrap();
        drop(listener);
        assert!(check(&addr.to_string()).is_err());
    }
}
