// three.js r187, the parts pass.html uses (bundled by scripts/vendor_three.sh)
export {
  WebGLRenderer, Scene, PerspectiveCamera, Object3D, Mesh, BufferGeometry, BufferAttribute,
  MeshBasicMaterial, ShaderMaterial, Color, Vector2, Vector3, Quaternion, Matrix4,
  BoxGeometry, SphereGeometry, CylinderGeometry, CapsuleGeometry, PlaneGeometry, GridHelper,
  Raycaster, Points, PointsMaterial, Line, LineBasicMaterial, DoubleSide, FrontSide,
  SRGBColorSpace
} from 'three';
export { OrbitControls } from 'three/examples/jsm/controls/OrbitControls.js';
