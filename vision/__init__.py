"""Onboard colour vision: colour tables, segmentation, ball/beacon/goal recognition (docs/vision.md).

Importing vision loads neither OpenCV nor the simulator; segmentation imports OpenCV on use.
"""
