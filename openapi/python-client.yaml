# openapi-python-client settings of the SDK round trip (scripts/e2e.sh).
project_name_override: pedplan-client
package_name_override: pedplan_client
# No formatter run on the generated code (it is built, used and thrown away).
post_hooks: []
