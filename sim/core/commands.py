"""A command's task-specific fields (the persona stage's `people`) and their refusal.

The stream checks a command's actions itself (`physics.control.ActionError`); fields that
only one task takes are checked by that task (`Task.parse_command_fields`) and refused with
`CommandRefused`, whose message names the field: the stream closes with 1007 and it."""

from __future__ import annotations


class CommandRefused(ValueError):
    """A command's task-specific field cannot be used; the message names the field."""
