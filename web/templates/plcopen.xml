<?xml version="1.0" encoding="UTF-8"?>
<project xmlns="http://www.plcopen.org/xml/tc6_0201" xmlns:xhtml="http://www.w3.org/1999/xhtml">
  <fileHeader companyName="hydrotune" productName="hydrotune" productVersion="{{ version }}" creationDateTime="{{ created }}"/>
  <contentHeader name="{{ project }}">
    <Comment>{{ comment }}</Comment>
    <coordinateInfo>
      <fbd><scaling x="1" y="1"/></fbd>
      <ld><scaling x="1" y="1"/></ld>
      <sfc><scaling x="1" y="1"/></sfc>
    </coordinateInfo>
  </contentHeader>
  <types>
    <dataTypes/>
    <pous>
{%- for pou in pous %}
      <pou name="{{ pou.name }}" pouType="functionBlock">
        <interface>
{%- for list in pou.lists %}
          <{{ list.tag }}{% if list.constant %} constant="true"{% endif %}>
{%- for v in list.vars %}
            <variable name="{{ v.name }}">
              <type>{{ v.type_xml|safe }}</type>
{%- if !v.init_xml.is_empty() %}
              <initialValue>{{ v.init_xml|safe }}</initialValue>
{%- endif %}
              <documentation><xhtml:p>{{ v.doc }}</xhtml:p></documentation>
            </variable>
{%- endfor %}
          </{{ list.tag }}>
{%- endfor %}
        </interface>
        <body>
          <ST><xhtml:p>{{ pou.body }}</xhtml:p></ST>
        </body>
        <documentation><xhtml:p>{{ pou.doc }}</xhtml:p></documentation>
      </pou>
{%- endfor %}
    </pous>
  </types>
  <instances>
    <configurations/>
  </instances>
</project>
