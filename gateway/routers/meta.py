"""The gateway's own open documents: the aggregated OpenAPI of every service and its docs."""

from __future__ import annotations

from fastapi import APIRouter
from fastapi.openapi.docs import get_swagger_ui_html
from fastapi.responses import HTMLResponse, JSONResponse

from gateway.dependencies import PartsDep

router = APIRouter()


@router.get("/openapi.json", include_in_schema=False)
async def openapi(parts: PartsDep) -> JSONResponse:
    return JSONResponse(await parts.openapi.document())


@router.get("/docs", include_in_schema=False)
async def docs() -> HTMLResponse:
    return get_swagger_ui_html(openapi_url="/openapi.json", title="HRI platform API")
