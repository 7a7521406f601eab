# The linter's rules for server/openapi.json as halfwayd serves it: Redocly's recommended set.
extends:
  - recommended
rules:
  # The project publishes no licence yet; naming one here would claim what is not decided.
  info-license: off
  # Examples are still validated against their schemas, as the recommended set does, but
  # without the rule's own default of adding "no additional properties" to every subschema:
  # the scene schema says additionalProperties: false itself wherever it means it, and the
  # injected one breaks its if / then / else (a camera's else-branch would refuse eye and at).
  no-invalid-media-type-examples:
    severity: error
    allowAdditionalProperties: true
