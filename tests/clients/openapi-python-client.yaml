# openapi-python-client settings for the generated Python client of tests/clients/run.sh.
project_name_override: mixlogic-client
package_name_override: mixlogic_client
# NDJSON has no decoder of its own in the generator: read as text, then line by line.
content_type_overrides:
  application/x-ndjson: text/plain
post_hooks: []
