//! The loopback restriction acts on the sockets std and socket2 make (they call libc's
//! `bind`, which the node binaries define). Its own test binary: the restriction is
//! process-wide and cannot be undone.

use std::net::{Ipv4Addr, Ipv6Addr, UdpSocket};

#[test]
fn wildcard_binds_go_to_the_loopback_once_restricted() {
    let before = UdpSocket::bind("0.0.0.0:0").expect("bind before");
    assert_eq!(before.local_addr().unwrap().ip(), Ipv4Addr::UNSPECIFIED);
    drop(before);

    dbw_nodes::os_shim::restrict_to_loopback();
    assert!(dbw_nodes::os_shim::loopback_only());
    let v4 = UdpSocket::bind("0.0.0.0:0").expect("bind v4");
    assert_eq!(v4.local_addr().unwrap().ip(), Ipv4Addr::LOCALHOST);
    // An explicit address is bound as asked.
    let explicit = UdpSocket::bind("127.0.0.1:0").expect("bind explicit");
    assert_eq!(explicit.local_addr().unwrap().ip(), Ipv4Addr::LOCALHOST);
    // socket2, as RustDDS makes its listeners, goes the same way.
    let raw = socket2::Socket::new(socket2::Domain::IPV4, socket2::Type::DGRAM, None).unwrap();
    raw.bind(&"0.0.0.0:0".parse::<std::net::SocketAddr>().unwrap().into())
        .expect("bind socket2");
    let local = raw.local_addr().unwrap().as_socket().unwrap();
    assert_eq!(local.ip(), Ipv4Addr::LOCALHOST);
    // IPv6, where the machine has it.
    if let Ok(v6) = UdpSocket::bind("[::]:0") {
        assert_eq!(v6.local_addr().unwrap().ip(), Ipv6Addr::LOCALHOST);
    }
}
