<?xml version="1.0"?>
<commonRoad commonRoadVersion="2020a" benchmarkID="ZAM_Fuzz-2_1_T-1" timeStepSize="0.2">
  <lanelet id="1">
    <leftBound><point><x>0</x><y>2</y></point><point><x>20</x><y>2</y></point></leftBound>
    <rightBound><point><x>0</x><y>-2</y></point><point><x>5</x><y>-2</y></point><point><x>20</x><y>-2</y></point></rightBound>
    <adjacentLeft ref="2" drivingDir="opposite"/>
    <laneletType>urban</laneletType>
    <trafficSignRef ref="50"/>
  </lanelet>
  <lanelet id="2">
    <leftBound><point><x>20</x><y>6</y></point><point><x>0</x><y>6</y></point></leftBound>
    <rightBound><point><x>20</x><y>2</y></point><point><x>0</x><y>2</y></point></rightBound>
    <adjacentLeft ref="1" drivingDir="opposite"/>
    <laneletType>urban</laneletType>
  </lanelet>
  <lanelet id="3">
    <leftBound><point><x>8</x><y>-2</y></point><point><x>8</x><y>6</y></point></leftBound>
    <rightBound><point><x>11</x><y>-2</y></point><point><x>11</x><y>6</y></point></rightBound>
    <laneletType>crosswalk</laneletType>
  </lanelet>
  <trafficSign id="50">
    <trafficSignElement><trafficSignID>274</trafficSignID><additionalValue>13.9</additionalValue></trafficSignElement>
  </trafficSign>
  <staticObstacle id="8">
    <type>building</type>
    <shape><polygon><point><x>-5</x><y>10</y></point><point><x>5</x><y>10</y></point><point><x>0</x><y>15</y></point></polygon></shape>
    <initialState><position><point><x>0</x><y>0</y></point></position><orientation><exact>0</exact></orientation><time><exact>0</exact></time></initialState>
  </staticObstacle>
  <staticObstacle id="9">
    <type>parkedVehicle</type>
    <shape><rectangle><length>4</length><width>2</width></rectangle><circle><radius>1</radius><center><x>2</x><y>0</y></center></circle></shape>
    <initialState><position><point><x>15</x><y>-3</y></point></position><orientation><exact>0</exact></orientation><time><exact>0</exact></time></initialState>
  </staticObstacle>
  <dynamicObstacle id="10">
    <type>pedestrian</type>
    <shape><circle><radius>0.3</radius></circle></shape>
    <initialState>
      <position><circle><radius>0.5</radius><center><x>9</x><y>-3</y></center></circle></position>
      <orientation><intervalStart>1.4</intervalStart><intervalEnd>1.7</intervalEnd></orientation>
      <time><exact>2</exact></time>
    </initialState>
    <trajectory>
      <state><position><point><x>9</x><y>-2.7</y></point></position><time><exact>3</exact></time></state>
      <state><position><point><x>9</x><y>-2.4</y></point></position><time><exact>4</exact></time><velocity><exact>1.5</exact></velocity></state>
    </trajectory>
  </dynamicObstacle>
  <dynamicObstacle id="11">
    <type>bicycle</type>
    <shape><polygon><point><x>-1</x><y>-0.3</y></point><point><x>1</x><y>-0.3</y></point><point><x>1</x><y>0.3</y></point><point><x>-1</x><y>0.3</y></point></polygon></shape>
    <initialState><position><point><x>0</x><y>4</y></point></position><orientation><exact>3.1</exact></orientation><time><exact>0</exact></time><velocity><exact>4</exact></velocity></initialState>
  </dynamicObstacle>
  <planningProblem id="100">
    <initialState>
      <position><point><x>1</x><y>0</y></point></position>
      <orientation><exact>0</exact></orientation><time><exact>2</exact></time><velocity><exact>3</exact></velocity>
    </initialState>
    <goalState>
      <position><lanelet ref="1"/><circle><radius>2</radius><center><x>18</x><y>0</y></center></circle></position>
      <time><intervalStart>10</intervalStart><intervalEnd>14</intervalEnd></time>
    </goalState>
    <goalState><time><intervalStart>5</intervalStart><intervalEnd>6</intervalEnd></time></goalState>
  </planningProblem>
  <planningProblem id="200">
    <initialState>
      <position><point><x>19</x><y>4</y></point></position>
      <orientation><exact>3.14159</exact></orientation><time><exact>0</exact></time><velocity><exact>0</exact></velocity>
    </initialState>
    <goalState><position><point><x>2</x><y>4</y></point></position><time><exact>8</exact></time></goalState>
  </planningProblem>
</commonRoad>
