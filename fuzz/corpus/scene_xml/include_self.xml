<scene><include filename="fuzz.xml"/><include filename="/nonexistent/x.xml"/></scene>
