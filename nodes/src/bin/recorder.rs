//! The `recorder` node: parses the ROS command line and hands over to
//! [`dbw_nodes::recorder_node::run`].

fn main() -> std::process::ExitCode {
    dbw_nodes::runtime::main_with("recorder", dbw_nodes::recorder_node::run)
}
