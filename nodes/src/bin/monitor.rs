//! The `monitor` node: parses the ROS command line and hands over to
//! [`dbw_nodes::monitor_node::run`].

fn main() -> std::process::ExitCode {
    dbw_nodes::runtime::main_with("monitor", dbw_nodes::monitor_node::run)
}
