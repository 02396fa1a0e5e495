%YAML:1.0
---%YAML:nam.10
es:
-