<scene version="0.6.0">
  <default name="a" value="0.2"/>
  <integrator type="path"><integer name="maxDepth" value="4"/></integrator>
  <sensor type="perspective"><float name="fov" value="45"/><string name="fovAxis" value="diagonal"/>
    <transform name="toWorld"><lookat origin="0, 1, 4" target="0, 0, 0" up="0, 1, 0"/></transform>
    <film type="hdrfilm"><integer name="width" value="8"/><integer name="height" value="6"/></film></sensor>
  <bsdf type="roughplastic" id="p"><float name="alpha" value="$a"/><srgb name="diffuseReflectance" value="#80a0c0"/></bsdf>
  <shape type="rectangle"><transform name="toWorld"><scale value="3"/><rotate x="1" angle="-90"/></transform>
    <bsdf type="blendbsdf"><float name="weight" value="0.3"/><bsdf type="diffuse"/>
      <bsdf type="roughconductor"><string name="material" value="Au"/></bsdf></bsdf></shape>
  <shape type="sphere"><point name="center" x="0" y="0.5" z="0"/><float name="radius" value="0.5"/><ref id="p"/></shape>
  <shape type="cylinder"><float name="radius" value="0.2"/><bsdf type="twosided"><bsdf type="roughcoating">
    <bsdf type="diffuse"/></bsdf></bsdf></shape>
  <shape type="disk"><transform name="toWorld"><translate y="3"/><rotate x="1" angle="90"/></transform>
    <emitter type="area"><rgb name="radiance" value="5, 5, 5"/></emitter></shape>
</scene>
