"""Request and response models of the HTTP API, one module per resource, each a family
(`RunCreate`, `RunUpdate`, `RunPublic`, `RunsPublic`).

They document the API in /docs, and the dashboard's TypeScript types are generated from that
OpenAPI (frontend/scripts/gen-api.sh); the class names are the schema names there.
"""
