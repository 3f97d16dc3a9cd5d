//! The `controller` node: parses the ROS command line and hands over to
//! [`dbw_nodes::controller_node::run`].

fn main() -> std::process::ExitCode {
    dbw_nodes::runtime::main_with("controller", dbw_nodes::controller_node::run)
}
