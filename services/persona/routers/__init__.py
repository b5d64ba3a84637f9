"""The persona service's routers: personas, infusion jobs and databases, sessions, the stream."""
