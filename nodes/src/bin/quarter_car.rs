//! The `quarter_car` node: parses the ROS command line and hands over to
//! [`dbw_nodes::plant_node::run`].

fn main() -> std::process::ExitCode {
    dbw_nodes::runtime::main_with("quarter_car", dbw_nodes::plant_node::run)
}
