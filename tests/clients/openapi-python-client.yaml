# openapi-python-client settings for the generated Python client of tests/clients/run.sh.
project_name_override: mixlogic-client
package_name_override: mixlogic_client
# The generator decodes JSON, text/* and octet-stream only. NDJSON is read as text, then
# line by line; the OpenMetrics exposition of /metrics is text.
content_type_overrides:
  application/x-ndjson: text/plain
  application/openmetrics-text: text/plain
post_hooks: []
