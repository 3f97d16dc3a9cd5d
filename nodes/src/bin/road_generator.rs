//! The `road_generator` node: parses the ROS command line and hands over to
//! [`dbw_nodes::road_node::run`].

fn main() -> std::process::ExitCode {
    dbw_nodes::runtime::main_with("road_generator", dbw_nodes::road_node::run)
}
