//! The DDS participant of a node: the domain from `ROS_DOMAIN_ID`, and the network from
//! `ROS_AUTOMATIC_DISCOVERY_RANGE`.
//!
//! ros2-client reads neither. Unlike ROS 2, whose default range is SUBNET, an unset range
//! means LOCALHOST here: the participant binds and discovers on 127.0.0.1 only, so nothing
//! leaves the machine unless a user asks for SUBNET (or SYSTEM_DEFAULT) explicitly.
//! RustDDS itself binds its sockets to 0.0.0.0 whatever networks it is given;
//! [`crate::os_shim`] binds them to the loopback in LOCALHOST mode.

use std::net::{IpAddr, Ipv4Addr};

use ros2_client::Context;
use rustdds::DomainParticipantBuilder;

/// Why the participant could not be made.
#[derive(Debug, thiserror::Error)]
pub enum ContextError {
    /// `ROS_DOMAIN_ID` is not a domain number.
    #[error("ROS_DOMAIN_ID=`{0}`: expected an integer 0-232")]
    BadDomain(String),
    /// `ROS_AUTOMATIC_DISCOVERY_RANGE` has a value ROS 2 does not define.
    #[error(
        "ROS_AUTOMATIC_DISCOVERY_RANGE=`{0}`: expected LOCALHOST, SUBNET, OFF or SYSTEM_DEFAULT"
    )]
    BadRange(String),
    /// DDS refused.
    #[error("cannot create the DDS participant on domain {domain}: {message}")]
    Dds {
        /// The domain.
        domain: u16,
        /// RustDDS's message.
        message: String,
    },
}

/// Where discovery and data may go.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum DiscoveryRange {
    /// 127.0.0.1 only (the default here).
    Localhost,
    /// All interfaces (ROS 2's default; never used on the project's test machines).
    Subnet,
}

/// The domain and range the environment asks for.
pub fn from_environment() -> Result<(u16, DiscoveryRange), ContextError> {
    let domain = match std::env::var("ROS_DOMAIN_ID") {
        Ok(text) if !text.trim().is_empty() => {
            let d: u16 = text
                .trim()
                .parse()
                .map_err(|_| ContextError::BadDomain(text.clone()))?;
            if d > 232 {
                return Err(ContextError::BadDomain(text));
            }
            d
        }
        _ => 0,
    };
    let range = match std::env::var("ROS_AUTOMATIC_DISCOVERY_RANGE") {
        Err(_) => DiscoveryRange::Localhost,
        Ok(text) => match text.trim().to_ascii_uppercase().as_str() {
            "" | "LOCALHOST" | "OFF" => DiscoveryRange::Localhost,
            "SUBNET" | "SYSTEM_DEFAULT" => DiscoveryRange::Subnet,
            _ => return Err(ContextError::BadRange(text)),
        },
    };
    Ok((domain, range))
}

/// A ros2-client context on its own participant, for the environment's domain and range.
pub fn make_context() -> Result<(Context, u16, DiscoveryRange), ContextError> {
    let (domain, range) = from_environment()?;
    crate::os_shim::install();
    if range == DiscoveryRange::Localhost {
        crate::os_shim::restrict_to_loopback();
    }
    let builder = DomainParticipantBuilder::new(domain);
    let builder = match range {
        DiscoveryRange::Localhost => builder.with_only_networks([IpAddr::V4(Ipv4Addr::LOCALHOST)]),
        DiscoveryRange::Subnet => builder,
    };
    let dds = |e: &dyn std::fmt::Debug| ContextError::Dds {
        domain,
        message: format!("{e:?}"),
    };
    let participant = builder.build().map_err(|e| dds(&e))?;
    let context = Context::from_domain_participant(participant).map_err(|e| dds(&e))?;
    Ok((context, domain, range))
}
