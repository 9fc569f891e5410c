"""FastAPI routers under `/api/v1`, one file per resource, and the error mapping."""
