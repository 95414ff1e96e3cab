"""Stance segmentation of a vertical GRF stream."""
