"""Typed async clients (httpx) for the platform's services. Each works against the service
directly or through the gateway: only the base URL and the API key differ."""

from shared.clients.base import ServiceClient, ServiceError
from shared.clients.llm import LLMClient

__all__ = ["LLMClient", "ServiceClient", "ServiceError"]
