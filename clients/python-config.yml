# openapi-python-client settings for clients/python (clients/regenerate.sh).
project_name_override: slimloc-client
package_name_override: slimloc_client
# The binary downloads (a version's .tar.gz, its preview PNG, a database photo) keep their true
# media types in the spec; the generator reads only application/octet-stream as bytes, so these
# map onto it and their operations return a File (bytes) instead of nothing.
content_type_overrides:
  application/gzip: application/octet-stream
  image/png: application/octet-stream
  image/jpeg: application/octet-stream
# No formatter afterwards: the output then depends only on the pinned generator (and
# openapi.json), so the staleness test compares like with like on any machine.
post_hooks: []
