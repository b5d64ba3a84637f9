"""The launcher: runs the whole platform on one machine (embedded Redis, every registered
service and the gateway as their own uvicorn processes), for `make up/down/status/demo`."""
