"""Helpers of the integration tests: launcher processes, rclpy probes, parameter files."""
