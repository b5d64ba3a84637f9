"""The MuJoCo simulator service (issue #3): tasks, scenes, WebSocket action streams."""
