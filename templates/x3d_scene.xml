{% macro node(n, pad) -%}
{% if "USE" in n %}<{{ n["type"] }} USE='{{ n["USE"] }}'></{{ n["type"] }}>{% else %}
<{{ n["type"] }}{% if n["DEF"] %} DEF='{{ n["DEF"] }}'{% endif %}{% for name, value in n["attrs"] %} {{ name }}='{{ value }}'{% endfor %}>
{% if n["script"] %}
{% for f in n["script"]["fields"] %}
{{ pad }}  <field accessType='{{ f["access"] }}' type='{{ f["type"] }}' name='{{ f["name"] }}'{% if f["value"] is not none %} value='{{ f["value"] }}'{% endif %}></field>
{% endfor %}
{{ pad }}  {{ n["script"]["source"] }}
{% endif %}
{% for name, items in n["children"] %}
{% for c in items %}
{{ pad }}  {{ node(c, pad ~ "  ") }}
{% endfor %}
{% endfor %}
{{ pad }}</{{ n["type"] }}>
{%- endif %}
{%- endmacro %}
{% macro scene(nodes, routes, pad) -%}
{% for n in nodes %}
{{ pad }}{{ node(n, pad) }}
{% endfor %}
{% for r in routes %}
{{ pad }}<ROUTE fromNode='{{ r.from_node }}' fromField='{{ r.from_field }}' toNode='{{ r.to_node }}' toField='{{ r.to_field }}'></ROUTE>
{% endfor %}
{%- endmacro %}
