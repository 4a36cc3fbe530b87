# expect: a mission must be a mapping of fields, got list
- just
- a list
