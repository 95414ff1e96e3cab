"""Readers of force recordings and writers/readers of bags (pure Python, no rclpy)."""
