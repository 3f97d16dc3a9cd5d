//! The `damper` node: parses the ROS command line and hands over to
//! [`dbw_nodes::damper_node::run`].

fn main() -> std::process::ExitCode {
    dbw_nodes::runtime::main_with("damper", dbw_nodes::damper_node::run)
}
