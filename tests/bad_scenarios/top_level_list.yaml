# mistake: a list instead of a mapping
# expect: expected a mapping of keys, got a list
- schema_version: 1
- name: base
