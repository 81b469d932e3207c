"""The browser demonstration tool: live view, demonstration and arena-building stages, recording."""
