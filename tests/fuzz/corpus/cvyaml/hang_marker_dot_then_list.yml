%YAML:1.0
---
names:AML¬
... 
  - a_m b-cÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿÿ