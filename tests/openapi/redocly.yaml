# Redocly's recommended rules, as they are: the CI lint of /v1/openapi.json must report 0 errors.
extends:
  - recommended
